// Causal attention of one head over a block of query rows (kernels.h), in three steps per
// tile of query rows: scores of the rows against tiles of 64 keys (the keys are cached
// transposed, so one query value is broadcast against 16 keys at a time), a softmax per
// row, then the weighted sum of value rows. A row's result depends only on its own query
// and position: scores past a row's position are zero weights, whose products add exact
// zeros, so rows computed together give what each gives alone.
#include <algorithm>
#include <cstring>

#include "kernels/kernels.h"
#include "kernels/kernels_simd.h"

namespace dancelm::kernels {

using simd::Lanes;

namespace {

struct AttentionArgs {
  const float* q;
  long q_stride;
  int nq, pos0;
  const float* keys_t;
  long key_stride;
  const float* values;
  long value_stride;
  int head_dim;
  float scale;
  float* out;
  long out_stride;
  float* scores;  // kMaxQueryRows x key_stride
};

// Each lane of 16 keys or dimensions is held as S registers of the variant (simd::Reg):
// GCC lowers a whole Lanes through the stack in the AVX2 variant.

// scores[r][p] = scale * sum_d q[r][d] k[p][d] for p in [0, keys), keys a multiple of
// 16 * KL (key_stride has room for it).
template <int R, int KL, int S>
DANCELM_INLINE void score_tile(const AttentionArgs& a, const float* q, int keys) {
  typedef typename simd::Reg<S>::F F;
  constexpr int kW = simd::Reg<S>::kWidth;
  for (int p0 = 0; p0 < keys; p0 += KL * simd::kLanes) {
    F acc[R][KL][S];
#pragma GCC unroll 4
    for (int r = 0; r < R; ++r)
#pragma GCC unroll 4
      for (int j = 0; j < KL; ++j)
#pragma GCC unroll 4
        for (int h = 0; h < S; ++h) acc[r][j][h] = F{};
    const float* kt = a.keys_t + p0;
#pragma GCC unroll 2
    for (int d = 0; d < a.head_dim; ++d) {
      F k[KL][S];
#pragma GCC unroll 4
      for (int j = 0; j < KL; ++j)
#pragma GCC unroll 4
        for (int h = 0; h < S; ++h)
          std::memcpy(&k[j][h],
                      kt + static_cast<long>(d) * a.key_stride + j * simd::kLanes + h * kW,
                      sizeof(F));
#pragma GCC unroll 4
      for (int r = 0; r < R; ++r) {
        const float x = q[static_cast<long>(r) * a.q_stride + d];
#pragma GCC unroll 4
        for (int j = 0; j < KL; ++j)
#pragma GCC unroll 4
          for (int h = 0; h < S; ++h) acc[r][j][h] += x * k[j][h];
      }
    }
    for (int r = 0; r < R; ++r)
      for (int j = 0; j < KL; ++j)
        for (int h = 0; h < S; ++h) {
          const F y = acc[r][j][h] * a.scale;
          std::memcpy(
              a.scores + static_cast<long>(r) * a.key_stride + p0 + j * simd::kLanes + h * kW, &y,
              sizeof y);
        }
  }
}

// In place over s[0, valid): exp(s - max), zeros from valid up to `span` (a multiple of
// 16); returns the sum of the exponentials (a fixed tree per lane of 16, then simd::sum).
template <int S>
DANCELM_INLINE float softmax_numerators(float* s, int valid, int span) {
  typedef typename simd::Reg<S>::F F;
  constexpr int kW = simd::Reg<S>::kWidth;
  float best = s[0];
  for (int p = 1; p < valid; ++p) best = s[p] > best ? s[p] : best;
  const F m = (F{} + best);
  F total[S] = {};
  const int lanes = (valid + simd::kLanes - 1) / simd::kLanes;
  for (int l = 0; l < lanes; ++l) {
    float* at = s + l * simd::kLanes;
    for (int h = 0; h < S; ++h) {
      F x;
      std::memcpy(&x, at + h * kW, sizeof x);
      x = x - m;
      simd::exp_reg<S>(x);
      std::memcpy(at + h * kW, &x, sizeof x);
    }
    if ((l + 1) * simd::kLanes > valid)  // the last lane: past `valid` are zero weights
      std::fill(at + (valid - l * simd::kLanes), at + simd::kLanes, 0.0f);
    for (int h = 0; h < S; ++h) {
      F x;
      std::memcpy(&x, at + h * kW, sizeof x);
      total[h] += x;
    }
  }
  const int zero_from = lanes * simd::kLanes;
  std::fill(s + zero_from, s + span, 0.0f);
  Lanes sum;
  std::memcpy(&sum, total, sizeof sum);
  return simd::sum(sum);
}

// out[r][d0 .. d0 + 16 VL) = inv[r] * sum_{p < keys} w[r][p] v[p][d0 ..].
template <int R, int VL, int S>
DANCELM_INLINE void value_tile(const AttentionArgs& a, int keys, int d0, const float* inv,
                               float* out) {
  typedef typename simd::Reg<S>::F F;
  constexpr int kW = simd::Reg<S>::kWidth;
  F acc[R][VL][S];
#pragma GCC unroll 4
  for (int r = 0; r < R; ++r)
#pragma GCC unroll 4
    for (int j = 0; j < VL; ++j)
#pragma GCC unroll 4
      for (int h = 0; h < S; ++h) acc[r][j][h] = F{};
  const float* v = a.values + d0;
#pragma GCC unroll 2
  for (int p = 0; p < keys; ++p) {
    F x[VL][S];
#pragma GCC unroll 4
    for (int j = 0; j < VL; ++j)
#pragma GCC unroll 4
      for (int h = 0; h < S; ++h)
        std::memcpy(&x[j][h], v + p * a.value_stride + j * simd::kLanes + h * kW, sizeof(F));
#pragma GCC unroll 4
    for (int r = 0; r < R; ++r) {
      const float w = a.scores[static_cast<long>(r) * a.key_stride + p];
#pragma GCC unroll 4
      for (int j = 0; j < VL; ++j)
#pragma GCC unroll 4
        for (int h = 0; h < S; ++h) acc[r][j][h] += w * x[j][h];
    }
  }
  for (int r = 0; r < R; ++r)
    for (int j = 0; j < VL; ++j) {
      float y[simd::kLanes];
      for (int h = 0; h < S; ++h) {
        const F part = acc[r][j][h] * inv[r];
        std::memcpy(y + h * kW, &part, sizeof part);
      }
      float* o = out + static_cast<long>(r) * a.out_stride + j * simd::kLanes;
      const int n = std::min(simd::kLanes, a.head_dim - d0 - j * simd::kLanes);
      for (int i = 0; i < n; ++i) o[i] = y[i];
    }
}

template <int R, int VL, int S>
DANCELM_INLINE void value_tile_lanes(const AttentionArgs& a, int keys, int d0, int lanes,
                                     const float* inv, float* out) {
  if constexpr (VL > 1) {
    if (lanes < VL) return value_tile_lanes<R, VL - 1, S>(a, keys, d0, lanes, inv, out);
  }
  value_tile<R, VL, S>(a, keys, d0, inv, out);
}

// Query rows [row, row + R).
template <int R, class Tiles>
DANCELM_INLINE void query_tile(const AttentionArgs& a, int row) {
  constexpr int kTileKeys = Tiles::kKeyLanes * simd::kLanes;
  const int keys = a.pos0 + row + R;  // the last row's keys
  const int span = (keys + kTileKeys - 1) / kTileKeys * kTileKeys;
  score_tile<R, Tiles::kKeyLanes, Tiles::kSplit>(a, a.q + row * a.q_stride, span);
  float inv[R];
  for (int r = 0; r < R; ++r)
    inv[r] = 1.0f / softmax_numerators<Tiles::kSplit>(
                        a.scores + static_cast<long>(r) * a.key_stride, a.pos0 + row + r + 1, span);
  const int lanes = (a.head_dim + simd::kLanes - 1) / simd::kLanes;
  for (int l = 0; l < lanes; l += 4)
    value_tile_lanes<R, 4, Tiles::kSplit>(a, keys, l * simd::kLanes, std::min(4, lanes - l), inv,
                                          a.out + row * a.out_stride + l * simd::kLanes);
}

template <int R, class Tiles>
DANCELM_INLINE void query_rows(const AttentionArgs& a, int row, int rows) {
  if constexpr (R > 1) {
    if (rows < R) return query_rows<R - 1, Tiles>(a, row, rows);
  }
  query_tile<R, Tiles>(a, row);
}

template <class Tiles>
DANCELM_INLINE void attention_rows(const AttentionArgs& a) {
  for (int r = 0; r < a.nq; r += Tiles::kQueryRows)
    query_rows<Tiles::kQueryRows, Tiles>(a, r, std::min(Tiles::kQueryRows, a.nq - r));
}

#ifdef DANCELM_X86_VARIANTS
DANCELM_TARGET_AVX512 void attention_avx512(const AttentionArgs& a) {
  attention_rows<simd::Avx512Tiles>(a);
}
DANCELM_TARGET_AVX2 void attention_avx2(const AttentionArgs& a) {
  attention_rows<simd::Avx2Tiles>(a);
}
#endif
void attention_base(const AttentionArgs& a) { attention_rows<simd::BaseTiles>(a); }

using AttentionFn = void (*)(const AttentionArgs&);

AttentionFn attention_fn() {
  static const AttentionFn fn = [] {
#ifdef DANCELM_X86_VARIANTS
    switch (simd::variant()) {
      case simd::Variant::kAvx512:
        return &attention_avx512;
      case simd::Variant::kAvx2:
        return &attention_avx2;
      case simd::Variant::kBase:
        break;
    }
#endif
    return &attention_base;
  }();
  return fn;
}

}  // namespace

size_t attention_scratch_floats(long key_stride) {
  return static_cast<size_t>(simd::kMaxQueryRows) * key_stride;
}

void attention(const float* q, long q_stride, int nq, int pos0, const float* keys_t,
               long key_stride, const float* values, long value_stride, int head_dim, float scale,
               float* out, long out_stride, float* scratch) {
  if (nq <= 0) return;
  const AttentionArgs a{q,          q_stride,   nq,           pos0,     keys_t,
                        key_stride, values,     value_stride, head_dim, scale,
                        out,        out_stride, scratch};
  attention_fn()(a);
}

}  // namespace dancelm::kernels
