#include "model/block_stack.h"

#include <omp.h>

#include <algorithm>
#include <cmath>

#include "base/error.h"

namespace dancelm {

std::vector<float> take_tensor(TensorMap& tensors, const std::string& name, size_t size,
                               const std::string& what) {
  auto it = tensors.find(name);
  if (it == tensors.end()) throw Error(what + ": missing tensor '" + name + "'");
  if (it->second.size() != size)
    throw Error(what + ": tensor '" + name + "' has " + std::to_string(it->second.size()) +
                " values, expected " + std::to_string(size));
  std::vector<float> out = std::move(it->second);
  tensors.erase(it);
  return out;
}

int resolve_threads(const KVCache& cache, int model_threads) {
  omp_set_dynamic(cache.threads() <= 0 && model_threads <= 0);
  if (cache.threads() > 0) return cache.threads();
  return model_threads > 0 ? model_threads : omp_get_max_threads();
}

KVCache::KVCache(const StackConfig& config, int batch)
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

BlockStack::BlockStack(const StackConfig& config, TensorMap& tensors, const std::string& prefix,
                       const std::string& final_norm, const std::string& what,
                       kernels::Precision weights)
    : config_(config) {
  const size_t C = config.n_embd;
  for (int i = 0; i < config.n_layer; ++i) {
    const std::string p = prefix + std::to_string(i) + ".";
    Layer L;
    L.ln1_w = take_tensor(tensors, p + "ln_1.weight", C, what);
    L.ln1_b = take_tensor(tensors, p + "ln_1.bias", C, what);
    // Packed one at a time, the file's copy freed at once: the load never holds more than
    // one extra matrix.
    auto packed = [&](const std::string& name, size_t out, size_t in) {
      const std::vector<float> w = take_tensor(tensors, p + name, out * in, what);
      return kernels::PackedMatrix(w.data(), static_cast<int>(out), static_cast<int>(in), weights);
    };
    L.attn_w = packed("attn.c_attn.weight", 3 * C, C);
    L.attn_b = take_tensor(tensors, p + "attn.c_attn.bias", 3 * C, what);
    L.proj_w = packed("attn.c_proj.weight", C, C);
    L.proj_b = take_tensor(tensors, p + "attn.c_proj.bias", C, what);
    L.ln2_w = take_tensor(tensors, p + "ln_2.weight", C, what);
    L.ln2_b = take_tensor(tensors, p + "ln_2.bias", C, what);
    L.fc_w = packed("mlp.c_fc.weight", 4 * C, C);
    L.fc_b = take_tensor(tensors, p + "mlp.c_fc.bias", 4 * C, what);
    L.fc_proj_w = packed("mlp.c_proj.weight", C, 4 * C);
    L.fc_proj_b = take_tensor(tensors, p + "mlp.c_proj.bias", C, what);
    layers_.push_back(std::move(L));
  }
  lnf_w_ = take_tensor(tensors, final_norm + ".weight", C, what);
  lnf_b_ = take_tensor(tensors, final_norm + ".bias", C, what);
}

int64_t BlockStack::parameter_count() const {
  const int64_t C = config_.n_embd;
  return static_cast<int64_t>(config_.n_layer) * (12 * C * C + 13 * C) + 2 * C;
}

int64_t BlockStack::matrix_bytes() const {
  int64_t b = 0;
  for (const Layer& L : layers_)
    b += L.attn_w.bytes() + L.proj_w.bytes() + L.fc_w.bytes() + L.fc_proj_w.bytes();
  return b;
}

namespace {

size_t work_floats(int rows, int C, int threads, long key_stride) {
  return static_cast<size_t>(rows) * (C + C + 3 * C + C + 4 * C) +
         static_cast<size_t>(threads) * kernels::attention_scratch_floats(key_stride);
}

}  // namespace

float* BlockStack::input_rows(KVCache& cache, int n) const {
  if (cache.block_ != config_.block_size || cache.embd_ != config_.n_embd)
    throw Error("the KV cache was made for another model");
  // Room for every thread count up to the machine's: run() may use any of them.
  const size_t need =
      work_floats(cache.batch() * n, config_.n_embd,
                  std::max(omp_get_max_threads(), std::max(1, cache.threads())), cache.key_stride_);
  if (cache.work_.size() < need) cache.work_.resize(need);
  return cache.work_.data();
}

void BlockStack::run(KVCache& cache, int n, int nt) const {
  const int B = cache.batch();
  const int C = config_.n_embd, H = config_.n_head, hd = config_.head_dim();
  const int rows = B * n;
  const int start = cache.length_;
  if (start + n > config_.block_size)
    throw Error("transformer: " + std::to_string(start + n) +
                " positions exceed the model's window of " + std::to_string(config_.block_size));
  const long key_stride = cache.key_stride_, value_stride = cache.value_stride_;
  const size_t scratch_per_thread = kernels::attention_scratch_floats(key_stride);
  if (cache.work_.size() < work_floats(rows, C, nt, key_stride))
    cache.work_.resize(work_floats(rows, C, nt, key_stride));
  float* x = cache.work_.data();
  float* h = x + static_cast<size_t>(rows) * C;
  float* qkv = h + static_cast<size_t>(rows) * C;
  float* att = qkv + static_cast<size_t>(rows) * 3 * C;
  float* f = att + static_cast<size_t>(rows) * C;
  float* scratch_all = f + static_cast<size_t>(rows) * 4 * C;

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
  for (size_t l = 0; l < layers_.size(); ++l) {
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
}

void BlockStack::final_norm(const float* x, int rows, float* out) const {
  kernels::layer_norm(x, rows, config_.n_embd, lnf_w_.data(), lnf_b_.data(), out);
}

}  // namespace dancelm
