// The native GPT (scripts/model.py is the reference): fp32 weights, a KV cache per batch of
// sequences, and one forward call that appends any number of tokens to every sequence of
// the batch at once (batched prefill; one token each is a decoding step).
#pragma once
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "model_config.h"

namespace dancelm {

// Keys and values of every layer for `batch` sequences that all hold `length()` tokens.
// Layout: [layer][sequence][position][n_embd], head h at columns h*head_dim.
class KVCache {
 public:
  KVCache(const ModelConfig& config, int batch);
  int batch() const { return batch_; }
  int length() const { return length_; }
  int capacity() const { return block_; }
  void clear() { length_ = 0; }
  size_t bytes() const { return (k_.size() + v_.size()) * sizeof(float); }
  // OpenMP threads for forward passes on this cache (per run, so that runs in different
  // threads do not share a setting); 0: the transformer's setting.
  void set_threads(int threads) { threads_ = threads; }
  int threads() const { return threads_; }

 private:
  friend class Transformer;
  float* k(int layer, int seq, int pos) { return k_.data() + index(layer, seq, pos); }
  float* v(int layer, int seq, int pos) { return v_.data() + index(layer, seq, pos); }
  size_t index(int layer, int seq, int pos) const {
    return ((static_cast<size_t>(layer) * batch_ + seq) * block_ + pos) * embd_;
  }
  int batch_, block_, embd_, length_ = 0, threads_ = 0;
  std::vector<float> k_, v_;
  std::vector<float> work_;  // activations of forward(), kept to avoid reallocating per step
};

enum class Logits { kNone, kLast, kAll };

class Transformer {
 public:
  // Takes the tensors named as in expected_tensors(config) (shapes already checked by the
  // model file reader; checked again here). `what` names the source in errors.
  Transformer(const ModelConfig& config, std::map<std::string, std::vector<float>> tensors,
              const std::string& what);

  const ModelConfig& config() const { return config_; }
  int64_t parameter_count() const;
  int64_t weight_bytes() const { return parameter_count() * 4; }
  // OpenMP threads used by forward(); 0 (the default) means omp_get_max_threads().
  void set_threads(int threads) { threads_ = threads; }
  int threads() const;

  // Appends tokens[s * n + i] (sequence s, i < n) to every sequence of the cache at positions
  // cache.length() .. + n - 1, and advances the cache. Logits written to `logits`:
  // kLast: batch x vocab (the last new position of each sequence); kAll: batch x n x vocab.
  // Throws dancelm::Error when the window would overflow or a token id is out of range.
  void forward(KVCache& cache, const std::vector<int>& tokens, int n, Logits which,
               std::vector<float>* logits) const;

 private:
  struct Layer {
    std::vector<float> ln1_w, ln1_b, attn_w, attn_b, proj_w, proj_b;
    std::vector<float> ln2_w, ln2_b, fc_w, fc_b, fc_proj_w, fc_proj_b;
  };
  void forward_chunk(KVCache& cache, const int* tokens, int n_total, int first, int n,
                     Logits which, std::vector<float>* logits) const;

  ModelConfig config_;
  std::vector<float> wte_, wpe_, lnf_w_, lnf_b_;
  std::vector<Layer> layers_;
  int threads_ = 0;
};

}  // namespace dancelm
