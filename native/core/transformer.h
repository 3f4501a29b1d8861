// The native GPT (scripts/model.py is the reference): fp32 weights, a KV cache per batch of
// sequences, and one forward call that appends any number of tokens to every sequence of
// the batch at once (batched prefill; one token each is a decoding step).
#pragma once
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "aligned.h"
#include "kernels.h"
#include "model_config.h"

namespace dancelm {

// Keys and values of every layer for `batch` sequences that all hold `length()` tokens.
// Keys are stored transposed per head, [layer][sequence][head][dimension][position] with
// room for block_size rounded up to whole key tiles, so that attention broadcasts a query
// value against many keys; values per head, [layer][sequence][head][position][dimension]
// with the dimension padded with zeros to a multiple of 16.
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
  // Keys of one head: dimension d of position p at [d * key_stride() + p].
  float* keys_t(int layer, int seq, int head) {
    return k_.data() + ((static_cast<size_t>(layer) * batch_ + seq) * heads_ + head) *
                           head_dim_ * key_stride_;
  }
  // Values of one head: position p at [p * value_stride()].
  float* values(int layer, int seq, int head) {
    return v_.data() + ((static_cast<size_t>(layer) * batch_ + seq) * heads_ + head) *
                           block_ * value_stride_;
  }
  long key_stride() const { return key_stride_; }
  long value_stride() const { return value_stride_; }
  int batch_, block_, embd_, heads_, head_dim_, length_ = 0, threads_ = 0;
  long key_stride_, value_stride_;
  AlignedFloats k_, v_;
  AlignedFloats work_;  // activations of forward(), kept to avoid reallocating per step
};

enum class Logits { kNone, kLast, kAll };

class Transformer {
 public:
  // Takes the tensors named as in expected_tensors(config) (shapes already checked by the
  // model file reader; checked again here). `what` names the source in errors.
  // weights = kBf16 (an option; fp32 is the reference) stores the matrices and the tied
  // embedding rounded to bf16, halving the bytes a decoding step reads; activations,
  // sums, LayerNorm parameters and biases stay fp32.
  Transformer(const ModelConfig& config, std::map<std::string, std::vector<float>> tensors,
              const std::string& what, kernels::Precision weights = kernels::Precision::kFp32);

  const ModelConfig& config() const { return config_; }
  int64_t parameter_count() const;
  int64_t weight_bytes() const { return parameter_count() * 4; }  // as fp32, in the file
  kernels::Precision weight_precision() const { return weights_; }
  // Weight bytes one decoding step reads in this precision (all but one position row).
  int64_t step_weight_bytes() const;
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
    std::vector<float> ln1_w, ln1_b, attn_b, proj_b, ln2_w, ln2_b, fc_b, fc_proj_b;
    kernels::PackedMatrix attn_w, proj_w, fc_w, fc_proj_w;
  };
  void forward_chunk(KVCache& cache, const int* tokens, int n_total, int first, int n,
                     Logits which, std::vector<float>* logits) const;

  ModelConfig config_;
  std::vector<float> wte_, wpe_, lnf_w_, lnf_b_;
  kernels::PackedMatrix lm_head_;  // wte_ again, packed for the tied output layer
  std::vector<Layer> layers_;
  kernels::Precision weights_;
  int threads_ = 0;
};

}  // namespace dancelm
