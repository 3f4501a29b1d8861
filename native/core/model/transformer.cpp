#include "model/transformer.h"

#include <omp.h>

#include <algorithm>

#include "base/error.h"
#include "kernels/kernels.h"

namespace dancelm {

Transformer::Transformer(const ModelConfig& config, TensorMap tensors, const std::string& what,
                         kernels::Precision weights)
    : config_(config), weights_(weights) {
  config_.validate(what);
  const size_t C = config.n_embd;
  wte_ = take_tensor(tensors, "transformer.wte.weight", config.vocab_size * C, what);
  wpe_ = take_tensor(tensors, "transformer.wpe.weight", config.block_size * C, what);
  blocks_ =
      BlockStack(stack_config(), tensors, "transformer.h.", "transformer.ln_f", what, weights);
  // Tied: the embedding looked up is the same (rounded) matrix the output layer uses.
  if (weights == kernels::Precision::kBf16)
    for (float& w : wte_) w = kernels::round_to_bf16(w);
  lm_head_ = kernels::PackedMatrix(wte_.data(), config.vocab_size, config.n_embd, weights);
  if (!tensors.empty()) throw Error(what + ": unexpected tensor '" + tensors.begin()->first + "'");
}

StackConfig Transformer::stack_config() const {
  return {config_.n_layer, config_.n_head, config_.n_embd, config_.block_size};
}

int64_t Transformer::parameter_count() const { return dancelm::parameter_count(config_); }

int64_t Transformer::step_weight_bytes() const {
  const int64_t C = config_.n_embd;
  const int64_t matrices = lm_head_.bytes() + blocks_.matrix_bytes();
  const int64_t vectors = (parameter_count() - static_cast<int64_t>(config_.vocab_size) * C -
                           static_cast<int64_t>(config_.block_size) * C -
                           static_cast<int64_t>(config_.n_layer) * 12 * C * C) *
                          4;
  return matrices + vectors + C * 4 + C * 4;  // + one embedding row and one position row
}

int Transformer::threads() const { return threads_ > 0 ? threads_ : omp_get_max_threads(); }

void Transformer::forward(KVCache& cache, const std::vector<int>& tokens, int n, Logits which,
                          std::vector<float>* logits) const {
  const int B = cache.batch();
  if (n < 0 || tokens.size() != static_cast<size_t>(B) * n)
    throw Error("transformer: expected " + std::to_string(B) + " x " + std::to_string(n) +
                " tokens, got " + std::to_string(tokens.size()));
  if (cache.capacity() != config_.block_size)
    throw Error("transformer: the KV cache was made for another model");
  if (cache.length() + n > config_.block_size)
    throw Error("transformer: " + std::to_string(cache.length() + n) +
                " tokens exceed the model's window of " + std::to_string(config_.block_size));
  for (int t : tokens)
    if (t < 0 || t >= config_.vocab_size)
      throw Error("transformer: token id " + std::to_string(t) + " outside the vocabulary of " +
                  std::to_string(config_.vocab_size));
  const size_t V = config_.vocab_size;
  if (logits) {
    if (which == Logits::kLast) logits->assign(B * V, 0.0f);
    if (which == Logits::kAll) logits->assign(static_cast<size_t>(B) * n * V, 0.0f);
  }
  if (n == 0) return;
  const int chunk = BlockStack::max_positions(B);
  for (int first = 0; first < n; first += chunk) {
    const int count = std::min(chunk, n - first);
    Logits here = which;
    if (which == Logits::kLast && first + count < n) here = Logits::kNone;
    forward_chunk(cache, tokens.data(), n, first, count, here, logits);
  }
}

void Transformer::forward_chunk(KVCache& cache, const int* tokens, int n_total, int first, int n,
                                Logits which, std::vector<float>* logits) const {
  const int B = cache.batch();
  const int C = config_.n_embd;
  const int V = config_.vocab_size;
  const int start = cache.length();
  const int nt = resolve_threads(cache, threads_);

  float* x = blocks_.input_rows(cache, n);
  for (int s = 0; s < B; ++s)
    for (int i = 0; i < n; ++i) {
      const int tok = tokens[static_cast<size_t>(s) * n_total + first + i];
      const float* te = wte_.data() + static_cast<size_t>(tok) * C;
      const float* pe = wpe_.data() + static_cast<size_t>(start + i) * C;
      float* xr = x + static_cast<size_t>(s * n + i) * C;
      for (int c = 0; c < C; ++c) xr[c] = te[c] + pe[c];
    }
  blocks_.run(cache, n, nt);
  x = blocks_.input_rows(cache, n);  // the residual stream (same storage)

  if (which == Logits::kNone || !logits) return;
  // Final LayerNorm and the tied output layer, only for the rows whose logits are wanted.
  std::vector<int> wanted;
  for (int s = 0; s < B; ++s) {
    if (which == Logits::kAll)
      for (int i = 0; i < n; ++i) wanted.push_back(s * n + i);
    else
      wanted.push_back(s * n + n - 1);
  }
  const int nw = static_cast<int>(wanted.size());
  std::vector<float> h(static_cast<size_t>(nw) * C), out(static_cast<size_t>(nw) * V);
  for (int w = 0; w < nw; ++w)
    blocks_.final_norm(x + static_cast<size_t>(wanted[w]) * C, 1,
                       h.data() + static_cast<size_t>(w) * C);
  kernels::linear(h.data(), nw, lm_head_, nullptr, out.data(), false, nt);
  for (int w = 0; w < nw; ++w) {
    const int s = wanted[w] / n, i = wanted[w] % n;
    const size_t dst = which == Logits::kAll ? (static_cast<size_t>(s) * n_total + first + i) * V
                                             : static_cast<size_t>(s) * V;
    std::copy(out.data() + static_cast<size_t>(w) * V, out.data() + static_cast<size_t>(w + 1) * V,
              logits->data() + dst);
  }
}

}  // namespace dancelm
