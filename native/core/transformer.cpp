#include "transformer.h"

#include <omp.h>

#include <algorithm>
#include <cmath>

#include "error.h"
#include "kernels.h"

namespace dancelm {

namespace {

// Rows (sequence positions over the whole batch) processed together: enough to reuse each
// weight row many times in prefill, few enough that activations stay small (about 2.6 MB at
// n_embd 512) whatever the prompt length.
constexpr int kMaxRows = 128;

std::vector<float> take(std::map<std::string, std::vector<float>>& tensors,
                        const std::string& name, size_t size, const std::string& what) {
  auto it = tensors.find(name);
  if (it == tensors.end()) throw Error(what + ": missing tensor '" + name + "'");
  if (it->second.size() != size)
    throw Error(what + ": tensor '" + name + "' has " + std::to_string(it->second.size()) +
                " values, expected " + std::to_string(size));
  std::vector<float> out = std::move(it->second);
  tensors.erase(it);
  return out;
}

}  // namespace

KVCache::KVCache(const ModelConfig& config, int batch)
    : batch_(batch), block_(config.block_size), embd_(config.n_embd) {
  if (batch < 1) throw Error("KV cache: batch must be at least 1, got " + std::to_string(batch));
  const size_t n = static_cast<size_t>(config.n_layer) * batch * block_ * embd_;
  k_.assign(n, 0.0f);
  v_.assign(n, 0.0f);
}

Transformer::Transformer(const ModelConfig& config,
                         std::map<std::string, std::vector<float>> tensors,
                         const std::string& what)
    : config_(config) {
  config_.validate(what);
  const size_t C = config.n_embd;
  wte_ = take(tensors, "transformer.wte.weight", config.vocab_size * C, what);
  wpe_ = take(tensors, "transformer.wpe.weight", config.block_size * C, what);
  for (int i = 0; i < config.n_layer; ++i) {
    const std::string p = "transformer.h." + std::to_string(i) + ".";
    Layer L;
    L.ln1_w = take(tensors, p + "ln_1.weight", C, what);
    L.ln1_b = take(tensors, p + "ln_1.bias", C, what);
    L.attn_w = take(tensors, p + "attn.c_attn.weight", 3 * C * C, what);
    L.attn_b = take(tensors, p + "attn.c_attn.bias", 3 * C, what);
    L.proj_w = take(tensors, p + "attn.c_proj.weight", C * C, what);
    L.proj_b = take(tensors, p + "attn.c_proj.bias", C, what);
    L.ln2_w = take(tensors, p + "ln_2.weight", C, what);
    L.ln2_b = take(tensors, p + "ln_2.bias", C, what);
    L.fc_w = take(tensors, p + "mlp.c_fc.weight", 4 * C * C, what);
    L.fc_b = take(tensors, p + "mlp.c_fc.bias", 4 * C, what);
    L.fc_proj_w = take(tensors, p + "mlp.c_proj.weight", 4 * C * C, what);
    L.fc_proj_b = take(tensors, p + "mlp.c_proj.bias", C, what);
    layers_.push_back(std::move(L));
  }
  lnf_w_ = take(tensors, "transformer.ln_f.weight", C, what);
  lnf_b_ = take(tensors, "transformer.ln_f.bias", C, what);
  if (!tensors.empty())
    throw Error(what + ": unexpected tensor '" + tensors.begin()->first + "'");
}

int64_t Transformer::parameter_count() const { return dancelm::parameter_count(config_); }

int Transformer::threads() const { return threads_ > 0 ? threads_ : omp_get_max_threads(); }

void Transformer::forward(KVCache& cache, const std::vector<int>& tokens, int n, Logits which,
                          std::vector<float>* logits) const {
  const int B = cache.batch();
  if (n < 0 || tokens.size() != static_cast<size_t>(B) * n)
    throw Error("transformer: expected " + std::to_string(B) + " x " + std::to_string(n) +
                " tokens, got " + std::to_string(tokens.size()));
  if (cache.block_ != config_.block_size || cache.embd_ != config_.n_embd)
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
  const int chunk = std::max(1, kMaxRows / B);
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
  const int C = config_.n_embd, H = config_.n_head, hd = config_.head_dim();
  const int V = config_.vocab_size;
  const int rows = B * n;
  const int start = cache.length_;
  const int nt = cache.threads() > 0 ? cache.threads() : threads();
  // Without an explicit thread count, let OpenMP use fewer threads when other programs keep
  // the cores busy (libgomp looks at the load average): a parallel region whose threads
  // wait for a core costs milliseconds instead of microseconds. A per-thread setting.
  omp_set_dynamic(cache.threads() <= 0 && threads_ <= 0);

  const size_t need = static_cast<size_t>(rows) * (C + C + 3 * C + C + 4 * C) +
                      static_cast<size_t>(nt) * config_.block_size;
  if (cache.work_.size() < need) cache.work_.resize(need);
  float* x = cache.work_.data();
  float* h = x + static_cast<size_t>(rows) * C;
  float* qkv = h + static_cast<size_t>(rows) * C;
  float* att = qkv + static_cast<size_t>(rows) * 3 * C;
  float* f = att + static_cast<size_t>(rows) * C;
  float* scores_all = f + static_cast<size_t>(rows) * 4 * C;

  for (int s = 0; s < B; ++s)
    for (int i = 0; i < n; ++i) {
      const int tok = tokens[static_cast<size_t>(s) * n_total + first + i];
      const float* te = wte_.data() + static_cast<size_t>(tok) * C;
      const float* pe = wpe_.data() + static_cast<size_t>(start + i) * C;
      float* xr = x + static_cast<size_t>(s * n + i) * C;
      for (int c = 0; c < C; ++c) xr[c] = te[c] + pe[c];
    }

  const float scale = 1.0f / std::sqrt(static_cast<float>(hd));
  for (int l = 0; l < config_.n_layer; ++l) {
    const Layer& L = layers_[l];
    kernels::layer_norm(x, rows, C, L.ln1_w.data(), L.ln1_b.data(), h);
    kernels::linear(h, rows, C, L.attn_w.data(), L.attn_b.data(), 3 * C, qkv, false, nt);
    for (int s = 0; s < B; ++s)
      for (int i = 0; i < n; ++i) {
        const float* r = qkv + static_cast<size_t>(s * n + i) * 3 * C;
        std::copy(r + C, r + 2 * C, cache.k(l, s, start + i));
        std::copy(r + 2 * C, r + 3 * C, cache.v(l, s, start + i));
      }
    const int items = rows * H;
    // Threads only pay off with enough work: a fork/join costs microseconds, and far more
    // when the cores are busy with other programs.
    const long attention_work = static_cast<long>(items) * (start + n) * hd;
    const int attention_threads = attention_work < 65536 ? 1 : nt;
#pragma omp parallel for num_threads(attention_threads) schedule(static)
    for (int item = 0; item < items; ++item) {
      float* scores = scores_all + static_cast<size_t>(omp_get_thread_num()) * config_.block_size;
      const int r = item / H, head = item % H;
      const int s = r / n, i = r % n;
      const int pos = start + i;  // attends positions 0..pos
      const float* q = qkv + static_cast<size_t>(r) * 3 * C + head * hd;
      kernels::attend(q, cache.k(l, s, 0) + head * hd, cache.v(l, s, 0) + head * hd, C, pos + 1,
                      hd, scale, scores, att + static_cast<size_t>(r) * C + head * hd);
    }
    kernels::linear(att, rows, C, L.proj_w.data(), L.proj_b.data(), C, x, true, nt);
    kernels::layer_norm(x, rows, C, L.ln2_w.data(), L.ln2_b.data(), h);
    kernels::linear(h, rows, C, L.fc_w.data(), L.fc_b.data(), 4 * C, f, false, nt);
    kernels::gelu(f, static_cast<long>(rows) * 4 * C, nt);
    kernels::linear(f, rows, 4 * C, L.fc_proj_w.data(), L.fc_proj_b.data(), C, x, true, nt);
  }
  cache.length_ = start + n;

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
  for (int w = 0; w < nw; ++w)
    kernels::layer_norm(x + static_cast<size_t>(wanted[w]) * C, 1, C, lnf_w_.data(),
                        lnf_b_.data(), h + static_cast<size_t>(w) * C);
  // qkv, f: free scratch large enough for nw x V when V <= 7C; otherwise allocate.
  std::vector<float> spill;
  float* out = qkv;
  if (static_cast<size_t>(nw) * V > static_cast<size_t>(rows) * 8 * C) {
    spill.resize(static_cast<size_t>(nw) * V);
    out = spill.data();
  }
  kernels::linear(h, nw, C, wte_.data(), nullptr, V, out, false, nt);
  for (int w = 0; w < nw; ++w) {
    const int s = wanted[w] / n, i = wanted[w] % n;
    const size_t dst = which == Logits::kAll
                           ? (static_cast<size_t>(s) * n_total + first + i) * V
                           : static_cast<size_t>(s) * V;
    std::copy(out + static_cast<size_t>(w) * V, out + static_cast<size_t>(w + 1) * V,
              logits->data() + dst);
  }
}

}  // namespace dancelm
