// The native flat GPT (scripts/dancelm_tools/model.py is the reference): token + learned position
// embeddings, a BlockStack, and the output layer tied to the token embedding. One forward
// call appends any number of tokens to every sequence of a batch at once (batched prefill;
// one token each is a decoding step).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "kernels/kernels.h"
#include "model/block_stack.h"
#include "model/model_config.h"

namespace dancelm {

enum class Logits { kNone, kLast, kAll };

class Transformer {
 public:
  // Takes the tensors named as in expected_tensors(config) (shapes already checked by the
  // model file reader; checked again here). `what` names the source in errors.
  // weights = kBf16 (an option; fp32 is the reference) stores the matrices and the tied
  // embedding rounded to bf16, halving the bytes a decoding step reads; activations,
  // sums, LayerNorm parameters and biases stay fp32.
  Transformer(const ModelConfig& config, TensorMap tensors, const std::string& what,
              kernels::Precision weights = kernels::Precision::kFp32);

  const ModelConfig& config() const { return config_; }
  StackConfig stack_config() const;
  KVCache new_cache(int batch) const { return KVCache(stack_config(), batch); }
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
  void forward_chunk(KVCache& cache, const int* tokens, int n_total, int first, int n, Logits which,
                     std::vector<float>* logits) const;

  ModelConfig config_;
  std::vector<float> wte_, wpe_;
  BlockStack blocks_;
  kernels::PackedMatrix lm_head_;  // wte_ again, packed for the tied output layer
  kernels::Precision weights_;
  int threads_ = 0;
};

}  // namespace dancelm
