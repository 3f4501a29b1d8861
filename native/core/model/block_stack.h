// A stack of GPT-2 blocks (pre-LayerNorm, causal multi-head attention, 4x GELU MLP) and
// its final LayerNorm, over input vectors that the caller provides, with a KV cache. Both
// architectures are built from it: the flat GPT (transformer.h: token + position
// embeddings, the stack, the tied output layer) and the frame-level model (frame_model.h:
// a temporal stack over frames and a channel-decoder stack over a frame's channels).
#pragma once
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "base/aligned.h"
#include "kernels/kernels.h"

namespace dancelm {

using TensorMap = std::map<std::string, std::vector<float>>;

// Takes tensor `name` of `size` values out of `tensors` (an Error naming `what` if it is
// missing or has another size).
std::vector<float> take_tensor(TensorMap& tensors, const std::string& name, size_t size,
                               const std::string& what);

struct StackConfig {
  int n_layer = 0;
  int n_head = 0;
  int n_embd = 0;
  int block_size = 0;  // positions the cache holds
  int head_dim() const { return n_embd / n_head; }
};

// Keys and values of every layer for `batch` sequences that all hold `length()` positions.
// Keys are stored transposed per head, [layer][sequence][head][dimension][position] with
// room for block_size rounded up to whole key tiles, so that attention broadcasts a query
// value against many keys; values per head, [layer][sequence][head][position][dimension]
// with the dimension padded with zeros to a multiple of 16.
class KVCache {
 public:
  KVCache(const StackConfig& config, int batch);
  int batch() const { return batch_; }
  int length() const { return length_; }
  int capacity() const { return block_; }
  void clear() { length_ = 0; }
  size_t bytes() const { return (k_.size() + v_.size()) * sizeof(float); }
  // OpenMP threads for forward passes on this cache (per run, so that runs in different
  // threads do not share a setting); 0: the model's setting.
  void set_threads(int threads) { threads_ = threads; }
  int threads() const { return threads_; }

 private:
  friend class BlockStack;
  // Keys of one head: dimension d of position p at [d * key_stride_ + p].
  float* keys_t(int layer, int seq, int head) {
    return k_.data() +
           ((static_cast<size_t>(layer) * batch_ + seq) * heads_ + head) * head_dim_ * key_stride_;
  }
  // Values of one head: position p at [p * value_stride_].
  float* values(int layer, int seq, int head) {
    return v_.data() +
           ((static_cast<size_t>(layer) * batch_ + seq) * heads_ + head) * block_ * value_stride_;
  }
  int batch_, block_, embd_, heads_, head_dim_, length_ = 0, threads_ = 0;
  long key_stride_, value_stride_;
  AlignedFloats k_, v_;
  AlignedFloats work_;  // activations of a forward pass, kept to avoid reallocating per step
};

class BlockStack {
 public:
  BlockStack() = default;
  // Takes `{prefix}{i}.ln_1.weight` ... `{prefix}{i}.mlp.c_proj.bias` for every layer and
  // `{final_norm}.weight`, `{final_norm}.bias` out of `tensors` (scripts/dancelm_tools/model.py
  // names).
  BlockStack(const StackConfig& config, TensorMap& tensors, const std::string& prefix,
             const std::string& final_norm, const std::string& what, kernels::Precision weights);

  const StackConfig& config() const { return config_; }
  int64_t parameter_count() const;
  int64_t matrix_bytes() const;  // packed weight matrices, in their precision

  // Rows that one call processes at most, over the whole batch: enough to reuse each weight
  // many times in a prefill, few enough that activations stay small.
  static constexpr int kMaxRows = 192;
  // Positions per sequence one call may take for this batch size.
  static int max_positions(int batch) { return kMaxRows / batch > 0 ? kMaxRows / batch : 1; }

  // The rows of the next call: batch x n input vectors (row s * n + i is position
  // cache.length() + i of sequence s) for the caller to fill; n <= max_positions(batch).
  float* input_rows(KVCache& cache, int n) const;
  // Runs the blocks over the rows input_rows returned, in place (they then hold the
  // residual stream), attending the cache and themselves, with `threads` OpenMP threads;
  // advances the cache by n. Throws when the cache would overflow.
  void run(KVCache& cache, int n, int threads) const;
  // The final LayerNorm of `rows` rows.
  void final_norm(const float* x, int rows, float* out) const;

 private:
  struct Layer {
    std::vector<float> ln1_w, ln1_b, attn_b, proj_b, ln2_w, ln2_b, fc_b, fc_proj_b;
    kernels::PackedMatrix attn_w, proj_w, fc_w, fc_proj_w;
  };
  StackConfig config_;
  std::vector<Layer> layers_;
  std::vector<float> lnf_w_, lnf_b_;
};

// Threads for a forward pass: the cache's setting, else the model's, else all cores. Without
// an explicit count OpenMP may use fewer when other programs keep the cores busy (libgomp
// looks at the load average): a parallel region whose threads wait for a core costs
// milliseconds instead of microseconds. Sets that (per-thread) OpenMP option.
int resolve_threads(const KVCache& cache, int model_threads);

}  // namespace dancelm
