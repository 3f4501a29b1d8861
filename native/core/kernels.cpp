#include "kernels.h"

#include <cmath>

namespace dancelm::kernels {

namespace {

#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__)
#define DANCELM_MULTIVERSION __attribute__((target_clones("avx512f", "fma", "default")))
#else
#define DANCELM_MULTIVERSION
#endif

#if defined(__GNUC__)
// The helpers must be inlined into each multiversioned caller to be compiled for its
// instruction set; left as calls they would run the baseline (SSE2) code.
#define DANCELM_INLINE [[gnu::always_inline]] inline
#else
#define DANCELM_INLINE inline
#endif

constexpr int kLanes = 16;  // independent partial sums: vectorises without -ffast-math

// 16 floats as one value: a zmm register in the AVX-512 clone, two ymm in the FMA one,
// four xmm in the baseline. Written explicitly because GCC keeps plain float accumulator
// arrays in memory here.
typedef float Lanes __attribute__((vector_size(kLanes * sizeof(float))));

// By reference: vectors passed by value change the ABI between the clones (-Wpsabi).
DANCELM_INLINE void load_lanes(Lanes& v, const float* p) { __builtin_memcpy(&v, p, sizeof v); }

// A tree of halvings (four shuffles and adds, not fifteen scalar adds).
DANCELM_INLINE float sum_lanes(const Lanes& v) {
  typedef float Half __attribute__((vector_size(8 * sizeof(float))));
  typedef float Quarter __attribute__((vector_size(4 * sizeof(float))));
  const Half h = __builtin_shufflevector(v, v, 0, 1, 2, 3, 4, 5, 6, 7) +
                 __builtin_shufflevector(v, v, 8, 9, 10, 11, 12, 13, 14, 15);
  const Quarter q = __builtin_shufflevector(h, h, 0, 1, 2, 3) +
                    __builtin_shufflevector(h, h, 4, 5, 6, 7);
  return (q[0] + q[2]) + (q[1] + q[3]);
}

// A block of (up to) 4 rows of X against 2 rows of W: 8 dot products sharing their loads.
// R and O are compile-time and the loops unrolled, so the accumulators stay in registers.
template <int R, int O>
DANCELM_INLINE void dot_block(const float* X, int in, const float* W, float* sums) {
  Lanes acc[R][O];
#pragma GCC unroll 4
  for (int r = 0; r < R; ++r)
#pragma GCC unroll 2
    for (int o = 0; o < O; ++o) acc[r][o] = Lanes{};
  int k = 0;
  for (; k + kLanes <= in; k += kLanes) {
    Lanes w[O];
#pragma GCC unroll 2
    for (int o = 0; o < O; ++o) load_lanes(w[o], W + static_cast<long>(o) * in + k);
#pragma GCC unroll 4
    for (int r = 0; r < R; ++r) {
      Lanes x;
      load_lanes(x, X + static_cast<long>(r) * in + k);
#pragma GCC unroll 2
      for (int o = 0; o < O; ++o) acc[r][o] += x * w[o];
    }
  }
  for (int r = 0; r < R; ++r)
    for (int o = 0; o < O; ++o) {
      float s = sum_lanes(acc[r][o]);
      for (int kk = k; kk < in; ++kk)
        s += X[static_cast<long>(r) * in + kk] * W[static_cast<long>(o) * in + kk];
      sums[r * O + o] = s;
    }
}

template <int O>
DANCELM_INLINE void dot_rows(const float* X, int R, int in, const float* W, float* sums) {
  switch (R) {
    case 4: dot_block<4, O>(X, in, W, sums); break;
    case 3: dot_block<3, O>(X, in, W, sums); break;
    case 2: dot_block<2, O>(X, in, W, sums); break;
    default: dot_block<1, O>(X, in, W, sums); break;
  }
}

// Output features [o_begin, o_end) for all rows.
DANCELM_MULTIVERSION
void linear_range(const float* X, int rows, int in, const float* W, const float* bias,
                  int out, float* Y, bool accumulate, int o_begin, int o_end) {
  float sums[8];
  for (int o = o_begin; o < o_end; o += 2) {
    const int O = (o + 1 < o_end) ? 2 : 1;
    const float* w = W + static_cast<long>(o) * in;
    for (int r = 0; r < rows; r += 4) {
      const int R = rows - r < 4 ? rows - r : 4;
      const float* x = X + static_cast<long>(r) * in;
      if (O == 2)
        dot_rows<2>(x, R, in, w, sums);
      else
        dot_rows<1>(x, R, in, w, sums);
      for (int rr = 0; rr < R; ++rr)
        for (int oo = 0; oo < O; ++oo) {
          float v = sums[rr * O + oo] + (bias ? bias[o + oo] : 0.0f);
          float& y = Y[static_cast<long>(r + rr) * out + o + oo];
          y = accumulate ? y + v : v;
        }
    }
  }
}

DANCELM_INLINE float dot_inline(const float* a, const float* b, int n) {
  Lanes acc = {};
  int k = 0;
  for (; k + kLanes <= n; k += kLanes) {
    Lanes x, y;
    load_lanes(x, a + k);
    load_lanes(y, b + k);
    acc += x * y;
  }
  float s = sum_lanes(acc);
  for (; k < n; ++k) s += a[k] * b[k];
  return s;
}

DANCELM_MULTIVERSION
void attend_impl(const float* q, const float* keys, const float* values, long stride, int count,
                 int hd, float scale, float* scores, float* out) {
  float best = -INFINITY;
  for (int p = 0; p < count; ++p) {
    scores[p] = dot_inline(q, keys + p * stride, hd) * scale;
    best = scores[p] > best ? scores[p] : best;
  }
  float total = 0.0f;
  for (int p = 0; p < count; ++p) {
    scores[p] = std::exp(scores[p] - best);
    total += scores[p];
  }
  const float inv = 1.0f / total;
  if (hd % kLanes == 0 && hd <= 8 * kLanes) {
    const int nv = hd / kLanes;
    Lanes o[8] = {};
    for (int p = 0; p < count; ++p) {
      const float w = scores[p] * inv;
      const float* v = values + p * stride;
#pragma GCC unroll 8
      for (int i = 0; i < 8; ++i) {
        if (i >= nv) break;
        Lanes x;
        load_lanes(x, v + i * kLanes);
        o[i] += w * x;
      }
    }
    for (int i = 0; i < nv; ++i) __builtin_memcpy(out + i * kLanes, &o[i], sizeof(Lanes));
    return;
  }
  for (int k = 0; k < hd; ++k) out[k] = 0.0f;
  for (int p = 0; p < count; ++p) {
    const float w = scores[p] * inv;
    const float* v = values + p * stride;
    for (int k = 0; k < hd; ++k) out[k] += w * v[k];
  }
}

DANCELM_MULTIVERSION
float dot_impl(const float* a, const float* b, int n) {
  float acc[kLanes] = {};
  int k = 0;
  for (; k + kLanes <= n; k += kLanes)
    for (int l = 0; l < kLanes; ++l) acc[l] += a[k + l] * b[k + l];
  float s = 0.0f;
  for (int l = 0; l < kLanes; ++l) s += acc[l];
  for (; k < n; ++k) s += a[k] * b[k];
  return s;
}

DANCELM_MULTIVERSION
void axpy_impl(float a, const float* x, float* y, int n) {
  for (int k = 0; k < n; ++k) y[k] += a * x[k];
}

}  // namespace

void linear(const float* X, int rows, int in, const float* W, const float* bias, int out,
            float* Y, bool accumulate, int threads) {
  // Chunks of 32 output features (64 KB of W at in = 512): enough to share out evenly,
  // few enough that scheduling costs nothing next to the arithmetic.
  constexpr int kChunk = 32;
  const int chunks = (out + kChunk - 1) / kChunk;
  const long work = static_cast<long>(rows) * in * out;
  const int nt = work < 32768 ? 1 : threads;
#pragma omp parallel for num_threads(nt) schedule(static)
  for (int c = 0; c < chunks; ++c) {
    const int o_begin = c * kChunk;
    const int o_end = o_begin + kChunk < out ? o_begin + kChunk : out;
    linear_range(X, rows, in, W, bias, out, Y, accumulate, o_begin, o_end);
  }
}

void layer_norm(const float* X, int rows, int n, const float* weight, const float* bias,
                float* Y, float eps) {
  for (int r = 0; r < rows; ++r) {
    const float* x = X + static_cast<long>(r) * n;
    float* y = Y + static_cast<long>(r) * n;
    double mean = 0.0;
    for (int i = 0; i < n; ++i) mean += x[i];
    mean /= n;
    double var = 0.0;
    for (int i = 0; i < n; ++i) var += (x[i] - mean) * (x[i] - mean);
    var /= n;
    const float m = static_cast<float>(mean);
    const float inv = static_cast<float>(1.0 / std::sqrt(var + eps));
    for (int i = 0; i < n; ++i) y[i] = (x[i] - m) * inv * weight[i] + bias[i];
  }
}

void gelu(float* x, long n, int threads) {
  const int nt = n < 16384 ? 1 : threads;
#pragma omp parallel for num_threads(nt) schedule(static)
  for (long i = 0; i < n; ++i) x[i] = 0.5f * x[i] * (1.0f + std::erf(x[i] * 0.70710678118654752f));
}

void attend(const float* q, const float* keys, const float* values, long stride, int count,
            int head_dim, float scale, float* scores, float* out) {
  attend_impl(q, keys, values, stride, count, head_dim, scale, scores, out);
}

float dot(const float* a, const float* b, int n) { return dot_impl(a, b, n); }
void axpy(float a, const float* x, float* y, int n) { axpy_impl(a, x, y, n); }

}  // namespace dancelm::kernels
