// The matrix product Y = X W^T + b on packed weights (kernels.h): a register tile of R rows
// x NP panels (16 outputs each) accumulates over the whole inner dimension, broadcasting
// one input value against a register of 16 weights. The panels a tile reads (NP x in x 16
// floats, at most 512 KB) stay in L2 while every row tile of the batch passes over them,
// so each weight is read from memory once per call: one pass when decoding, one per chunk
// of rows in a prefill.
#include <omp.h>

#include <algorithm>
#include <cstring>

#include "kernels/kernels.h"
#include "kernels/kernels_simd.h"

namespace dancelm::kernels {

float round_to_bf16(float x) {
  uint32_t bits;
  std::memcpy(&bits, &x, sizeof bits);
  if ((bits & 0x7fffffffu) > 0x7f800000u) return x;  // NaN stays NaN
  bits = (bits + 0x7fffu + ((bits >> 16) & 1u)) & 0xffff0000u;
  std::memcpy(&x, &bits, sizeof x);
  return x;
}

PackedMatrix::PackedMatrix(const float* W, int out, int in, Precision precision)
    : out_(out), in_(in), precision_(precision) {
  const size_t size = static_cast<size_t>(panels()) * in * kPanel;
  if (precision == Precision::kFp32)
    fp32_.assign(size, 0.0f);
  else
    bf16_.assign(size, 0);
  for (int o = 0; o < out; ++o) {
    const size_t at = panel_offset(o / kPanel) + o % kPanel;
    const float* src = W + static_cast<size_t>(o) * in;
    for (int k = 0; k < in; ++k) {
      const size_t i = at + static_cast<size_t>(k) * kPanel;
      if (precision == Precision::kFp32) {
        fp32_[i] = src[k];
      } else {
        const float r = round_to_bf16(src[k]);
        uint32_t bits;
        std::memcpy(&bits, &r, sizeof bits);
        bf16_[i] = static_cast<uint16_t>(bits >> 16);
      }
    }
  }
}

namespace {

struct LinearArgs {
  const float* X;
  int rows;
  const PackedMatrix* W;
  const float* bias;
  float* Y;
  bool accumulate;
};

// How far ahead (in 64-byte lines, one k step of one panel) the tile asks for weights:
// 1 KB per stream. Measured on one Ice Lake core streaming paper-sized layers: 4% faster
// than the hardware prefetcher alone (17.5 against 16.7 GB/s), 4 KB ahead no better.
constexpr int kPrefetchSteps = 16;

// A panel's kPanel outputs as S vectors of kPanel / S floats, S = Tiles::kSplit: one zmm for
// AVX-512, two ymm for AVX2, four xmm for the baseline. (GCC lowers a 64-byte vector type
// in code compiled for AVX2 through the stack: 1.7 GFLOP/s against 59 for two ymm.)
template <int S>
struct Split {
  static constexpr int kWidth = kPanel / S;
  typedef float V __attribute__((vector_size(kWidth * sizeof(float))));
  typedef uint16_t Bf16 __attribute__((vector_size(kWidth * sizeof(uint16_t))));
  typedef uint32_t Wide __attribute__((vector_size(kWidth * sizeof(uint32_t))));
};
template <int S>
DANCELM_INLINE void load_weights(typename Split<S>::V& w, const float* p) {
  std::memcpy(&w, p, sizeof w);
}
// bf16 to fp32 is exact: the 16 bits become the high half of the float.
template <int S>
DANCELM_INLINE void load_weights(typename Split<S>::V& w, const uint16_t* p) {
  typename Split<S>::Bf16 h;
  std::memcpy(&h, p, sizeof h);
  const typename Split<S>::Wide bits = __builtin_convertvector(h, typename Split<S>::Wide) << 16;
  std::memcpy(&w, &bits, sizeof w);
}

// R rows x NP panels. Every output element is a sequential sum over k, whatever R, NP and
// the split, so the result does not depend on how rows and panels are tiled.
// `panels` holds panel `panel` and the next NP - 1 ones, in * kPanel values apart.
template <class T, int R, int NP, int S>
DANCELM_INLINE void tile(const LinearArgs& a, int row, int panel, const T* panels) {
  typedef typename Split<S>::V V;
  constexpr int kW = Split<S>::kWidth;
  const int in = a.W->in(), out = a.W->out();
  const float* X = a.X + static_cast<long>(row) * in;
  const T* P[NP];
  for (int j = 0; j < NP; ++j) P[j] = panels + static_cast<long>(j) * in * kPanel;
  V acc[R][NP][S];
#pragma GCC unroll 8
  for (int r = 0; r < R; ++r)
#pragma GCC unroll 4
    for (int j = 0; j < NP; ++j)
#pragma GCC unroll 4
      for (int h = 0; h < S; ++h) acc[r][j][h] = V{};
#pragma GCC unroll 2
  for (int k = 0; k < in; ++k) {
    V w[NP][S];
#pragma GCC unroll 4
    for (int j = 0; j < NP; ++j) {
      __builtin_prefetch(P[j] + static_cast<long>(k + kPrefetchSteps) * kPanel);
#pragma GCC unroll 4
      for (int h = 0; h < S; ++h)
        load_weights<S>(w[j][h], P[j] + static_cast<long>(k) * kPanel + h * kW);
    }
#pragma GCC unroll 8
    for (int r = 0; r < R; ++r) {
      const float x = X[static_cast<long>(r) * in + k];
#pragma GCC unroll 4
      for (int j = 0; j < NP; ++j)
#pragma GCC unroll 4
        for (int h = 0; h < S; ++h) acc[r][j][h] += x * w[j][h];
    }
  }
  for (int j = 0; j < NP; ++j) {
    const int o0 = (panel + j) * kPanel;
    const int valid = std::min(kPanel, out - o0);
    for (int r = 0; r < R; ++r) {
      float* y = a.Y + static_cast<long>(row + r) * out + o0;
      float sums[kPanel];
      std::memcpy(sums, acc[r][j], sizeof sums);
      for (int i = 0; i < valid; ++i) {
        const float v = sums[i] + (a.bias ? a.bias[o0 + i] : 0.0f);
        y[i] = a.accumulate ? y[i] + v : v;
      }
    }
  }
}

template <class T, int R, int NP, int S>
DANCELM_INLINE void tile_panels(const LinearArgs& a, int row, int panel, int np, const T* panels) {
  if constexpr (NP > 1) {
    if (np < NP) return tile_panels<T, R, NP - 1, S>(a, row, panel, np, panels);
  }
  tile<T, R, NP, S>(a, row, panel, panels);
}

template <class T, int R, class Tiles>
DANCELM_INLINE void tile_rows(const LinearArgs& a, int row, int rows, int panel, int np,
                              const T* panels) {
  if constexpr (R > 1) {
    if (rows < R) return tile_rows<T, R - 1, Tiles>(a, row, rows, panel, np, panels);
  }
  tile_panels<T, R, Tiles::kPanels, Tiles::kSplit>(a, row, panel, np, panels);
}

template <class T, class Tiles>
DANCELM_INLINE void panel_group(const LinearArgs& a, int p, int np, const T* panels) {
  for (int r = 0; r < a.rows; r += Tiles::kRows)
    tile_rows<T, Tiles::kRows, Tiles>(a, r, std::min(Tiles::kRows, a.rows - r), p, np, panels);
}

// Scratch for bf16 panels widened to fp32, one per thread, kept between calls.
float* widened_scratch(size_t floats) {
  static thread_local AlignedFloats scratch;
  if (scratch.size() < floats) scratch.resize(floats);
  return scratch.data();
}

// Panels [p_begin, p_end) for all rows.
template <class Tiles>
DANCELM_INLINE void linear_panels(const LinearArgs& a, int p_begin, int p_end) {
  const PackedMatrix& W = *a.W;
  const bool bf16 = W.precision() == Precision::kBf16;
  // With several row tiles a bf16 panel group is widened to fp32 once rather than in every
  // tile (the conversions would compete with the multiply-adds); exact, so same results.
  const bool widen = bf16 && a.rows > Tiles::kRows;
  float* wide =
      widen ? widened_scratch(static_cast<size_t>(Tiles::kPanels) * W.in() * kPanel) : nullptr;
  for (int p = p_begin; p < p_end; p += Tiles::kPanels) {
    const int np = std::min(Tiles::kPanels, p_end - p);
    if (!bf16) {
      panel_group<float, Tiles>(a, p, np, W.panel(p));
    } else if (!widen) {
      panel_group<uint16_t, Tiles>(a, p, np, W.panel_bf16(p));
    } else {
      const uint16_t* src = W.panel_bf16(p);
      const long n = static_cast<long>(np) * W.in() * kPanel;
      constexpr int S = Tiles::kSplit;
      for (long i = 0; i < n; i += Split<S>::kWidth) {
        typename Split<S>::V w;
        load_weights<S>(w, src + i);
        std::memcpy(wide + i, &w, sizeof w);
      }
      panel_group<float, Tiles>(a, p, np, wide);
    }
  }
}

#ifdef DANCELM_X86_VARIANTS
DANCELM_TARGET_AVX512 void linear_avx512(const LinearArgs& a, int p0, int p1) {
  linear_panels<simd::Avx512Tiles>(a, p0, p1);
}
DANCELM_TARGET_AVX2 void linear_avx2(const LinearArgs& a, int p0, int p1) {
  linear_panels<simd::Avx2Tiles>(a, p0, p1);
}
#endif
void linear_base(const LinearArgs& a, int p0, int p1) { linear_panels<simd::BaseTiles>(a, p0, p1); }

using LinearFn = void (*)(const LinearArgs&, int, int);

LinearFn linear_fn() {
  static const LinearFn fn = [] {
#ifdef DANCELM_X86_VARIANTS
    switch (simd::variant()) {
      case simd::Variant::kAvx512:
        return &linear_avx512;
      case simd::Variant::kAvx2:
        return &linear_avx2;
      case simd::Variant::kBase:
        break;
    }
#endif
    return &linear_base;
  }();
  return fn;
}

}  // namespace

void linear(const float* X, int rows, const PackedMatrix& W, const float* bias, float* Y,
            bool accumulate, int threads) {
  if (rows <= 0 || W.out() <= 0) return;
  const LinearArgs a{X, rows, &W, bias, Y, accumulate};
  const LinearFn fn = linear_fn();
  const int panels = W.panels();
  // Threads only pay off with enough work: a fork/join costs microseconds, and far more
  // when the cores are busy with other programs.
  const long work = static_cast<long>(rows) * W.in() * W.out();
  const int nt = work < 65536 || panels < 2 ? 1 : std::min(threads, panels);
  if (nt <= 1) return fn(a, 0, panels);
  // One contiguous range of panels per thread (each weight read by one core only).
#pragma omp parallel num_threads(nt)
  {
    const int t = omp_get_thread_num(), n = omp_get_num_threads();
    const int p0 = static_cast<int>(static_cast<long>(panels) * t / n);
    const int p1 = static_cast<int>(static_cast<long>(panels) * (t + 1) / n);
    fn(a, p0, p1);
  }
}

void linear(const float* X, int rows, int in, const float* W, const float* bias, int out, float* Y,
            bool accumulate, int threads) {
  linear(X, rows, PackedMatrix(W, out, in), bias, Y, accumulate, threads);
}

}  // namespace dancelm::kernels
