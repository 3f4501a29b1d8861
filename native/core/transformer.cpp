#include "transformer.h"

#include <omp.h>

#include <algorithm>
#include <cmath>

#include "error.h"
#include "kernels.h"

namespace dancelm {

namespace {

// Rows (sequence positions over the whole batch) processed together: enough to reuse each
// weight many times in prefill (every chunk streams all weights from memory once), few
// enough that activations stay small (about 4 MB at n_embd 512) whatever the prompt length.
constexpr int kMaxRows = 192;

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
    : batch_(batch),
      block_(config.block_size),
      embd_(config.n_embd),
      heads_(config.n_head),
      head_dim_(config.head_dim()) {
  if (batch < 1) throw Error("KV cache: batch must be at least 1, got " + std::to_string(batch));
  key_stride_ = (block_ + kernels::kKeyTile - 1) / kernels::kKeyTile * kernels::kKeyTile;
  value_stride_ = (head_dim_ + 15) / 16 * 16;
  const size_t heads = static_cast<size_t>(config.n_layer) * batch * heads_;
  // Zeros: the value padding must be, and stale keys past length() must be finite.
  k_.assign(heads * head_dim_ * key_stride_, 0.0f);
  v_.assign(heads * block_ * value_stride_, 0.0f);
}

Transformer::Transformer(const ModelConfig& config,
                         std::map<std::string, std::vector<float>> tensors,
                         const std::string& what, kernels::Precision weights)
    : config_(config), weights_(weights) {
  config_.validate(what);
  const size_t C = config.n_embd;
  wte_ = take(tensors, "transformer.wte.weight", config.vocab_size * C, what);
  wpe_ = take(tensors, "transformer.wpe.weight", config.block_size * C, what);
  for (int i = 0; i < config.n_layer; ++i) {
    const std::string p = "transformer.h." + std::to_string(i) + ".";
    Layer L;
    L.ln1_w = take(tensors, p + "ln_1.weight", C, what);
    L.ln1_b = take(tensors, p + "ln_1.bias", C, what);
    // Packed one at a time, the file's copy freed at once: the load never holds more than
    // one extra matrix.
    auto packed = [&](const std::string& name, size_t out, size_t in) {
      const std::vector<float> w = take(tensors, p + name, out * in, what);
      return kernels::PackedMatrix(w.data(), static_cast<int>(out), static_cast<int>(in),
                                   weights);
    };
    L.attn_w = packed("attn.c_attn.weight", 3 * C, C);
    L.attn_b = take(tensors, p + "attn.c_attn.bias", 3 * C, what);
    L.proj_w = packed("attn.c_proj.weight", C, C);
    L.proj_b = take(tensors, p + "attn.c_proj.bias", C, what);
    L.ln2_w = take(tensors, p + "ln_2.weight", C, what);
    L.ln2_b = take(tensors, p + "ln_2.bias", C, what);
    L.fc_w = packed("mlp.c_fc.weight", 4 * C, C);
    L.fc_b = take(tensors, p + "mlp.c_fc.bias", 4 * C, what);
    L.fc_proj_w = packed("mlp.c_proj.weight", C, 4 * C);
    L.fc_proj_b = take(tensors, p + "mlp.c_proj.bias", C, what);
    layers_.push_back(std::move(L));
  }
  lnf_w_ = take(tensors, "transformer.ln_f.weight", C, what);
  lnf_b_ = take(tensors, "transformer.ln_f.bias", C, what);
  // Tied: the embedding looked up is the same (rounded) matrix the output layer uses.
  if (weights == kernels::Precision::kBf16)
    for (float& w : wte_) w = kernels::round_to_bf16(w);
  lm_head_ = kernels::PackedMatrix(wte_.data(), config.vocab_size, config.n_embd, weights);
  if (!tensors.empty())
    throw Error(what + ": unexpected tensor '" + tensors.begin()->first + "'");
}

int64_t Transformer::parameter_count() const { return dancelm::parameter_count(config_); }

int64_t Transformer::step_weight_bytes() const {
  const int64_t C = config_.n_embd;
  const int64_t matrices = lm_head_.bytes() +
                           static_cast<int64_t>(layers_.size()) *
                               (layers_[0].attn_w.bytes() + layers_[0].proj_w.bytes() +
                                layers_[0].fc_w.bytes() + layers_[0].fc_proj_w.bytes());
  const int64_t vectors = (parameter_count() - static_cast<int64_t>(config_.vocab_size) * C -
                           static_cast<int64_t>(config_.block_size) * C -
                           static_cast<int64_t>(layers_.size()) * 12 * C * C) * 4;
  return matrices + vectors + C * 4 + C * 4;  // + one embedding row and one position row
}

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

  const long key_stride = cache.key_stride(), value_stride = cache.value_stride();
  const size_t scratch_per_thread = kernels::attention_scratch_floats(key_stride);
  const size_t need = static_cast<size_t>(rows) * (C + C + 3 * C + C + 4 * C) +
                      static_cast<size_t>(nt) * scratch_per_thread;
  if (cache.work_.size() < need) cache.work_.resize(need);
  float* x = cache.work_.data();
  float* h = x + static_cast<size_t>(rows) * C;
  float* qkv = h + static_cast<size_t>(rows) * C;
  float* att = qkv + static_cast<size_t>(rows) * 3 * C;
  float* f = att + static_cast<size_t>(rows) * C;
  float* scratch_all = f + static_cast<size_t>(rows) * 4 * C;

  for (int s = 0; s < B; ++s)
    for (int i = 0; i < n; ++i) {
      const int tok = tokens[static_cast<size_t>(s) * n_total + first + i];
      const float* te = wte_.data() + static_cast<size_t>(tok) * C;
      const float* pe = wpe_.data() + static_cast<size_t>(start + i) * C;
      float* xr = x + static_cast<size_t>(s * n + i) * C;
      for (int c = 0; c < C; ++c) xr[c] = te[c] + pe[c];
    }

  const float scale = 1.0f / std::sqrt(static_cast<float>(hd));
  // Attention items: (sequence, head, block of query rows). Blocks of 32 rows share each
  // key and value read among several rows and still give two threads enough items.
  constexpr int kQueryBlock = 32;
  const int query_blocks = (n + kQueryBlock - 1) / kQueryBlock;
  const int items = B * H * query_blocks;
  // Threads only pay off with enough work: a fork/join costs microseconds, and far more
  // when the cores are busy with other programs.
  const long attention_work = static_cast<long>(B) * H * n * (start + n) * hd;
  const int attention_threads = attention_work < 65536 ? 1 : nt;
  for (int l = 0; l < config_.n_layer; ++l) {
    const Layer& L = layers_[l];
    kernels::layer_norm(x, rows, C, L.ln1_w.data(), L.ln1_b.data(), h);
    kernels::linear(h, rows, L.attn_w, L.attn_b.data(), qkv, false, nt);
    for (int s = 0; s < B; ++s)
      for (int head = 0; head < H; ++head) {
        float* kt = cache.keys_t(l, s, head);
        float* vs = cache.values(l, s, head);
        for (int i = 0; i < n; ++i) {
          const float* r = qkv + static_cast<size_t>(s * n + i) * 3 * C + head * hd;
          const int pos = start + i;
          for (int d = 0; d < hd; ++d) kt[d * key_stride + pos] = r[C + d];
          std::copy(r + 2 * C, r + 2 * C + hd, vs + pos * value_stride);
        }
      }
#pragma omp parallel for num_threads(attention_threads) schedule(static)
    for (int item = 0; item < items; ++item) {
      float* scratch = scratch_all + static_cast<size_t>(omp_get_thread_num()) * scratch_per_thread;
      const int s = item / (H * query_blocks), head = item / query_blocks % H;
      const int i0 = item % query_blocks * kQueryBlock;
      const int nq = std::min(kQueryBlock, n - i0);
      const size_t r0 = static_cast<size_t>(s) * n + i0;
      kernels::attention(qkv + r0 * 3 * C + head * hd, 3 * C, nq, start + i0,
                         cache.keys_t(l, s, head), key_stride, cache.values(l, s, head),
                         value_stride, hd, scale, att + r0 * C + head * hd, C, scratch);
    }
    kernels::linear(att, rows, L.proj_w, L.proj_b.data(), x, true, nt);
    kernels::layer_norm(x, rows, C, L.ln2_w.data(), L.ln2_b.data(), h);
    kernels::linear(h, rows, L.fc_w, L.fc_b.data(), f, false, nt);
    kernels::gelu(f, static_cast<long>(rows) * 4 * C, nt);
    kernels::linear(f, rows, L.fc_proj_w, L.fc_proj_b.data(), x, true, nt);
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
  kernels::linear(h, nw, lm_head_, nullptr, out, false, nt);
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
