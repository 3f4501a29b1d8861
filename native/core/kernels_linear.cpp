// The matrix product Y = X W^T + b on packed weights (kernels.h): a register tile of R rows
// x NP panels (16 outputs each) accumulates over the whole inner dimension, broadcasting
// one input value against a register of 16 weights. The panels a tile reads (NP x in x 16
// floats, at most 512 KB) stay in L2 while every row tile of the batch passes over them,
// so each weight is read from memory once per call: one pass when decoding, one per chunk
// of rows in a prefill.
#include <omp.h>

#include <algorithm>

#include "kernels.h"
#include "kernels_simd.h"

namespace dancelm::kernels {

using simd::Lanes;

PackedMatrix::PackedMatrix(const float* W, int out, int in) : out_(out), in_(in) {
  data_.assign(static_cast<size_t>(panels()) * in * kPanel, 0.0f);
  for (int o = 0; o < out; ++o) {
    float* dst = data_.data() + static_cast<size_t>(o / kPanel) * in * kPanel + o % kPanel;
    const float* src = W + static_cast<size_t>(o) * in;
    for (int k = 0; k < in; ++k) dst[static_cast<size_t>(k) * kPanel] = src[k];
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
// about 4 KB per stream, which keeps enough lines in flight to hide the memory latency
// when the tile is the only reader of a panel (decoding).
constexpr int kPrefetchSteps = 64;

// R rows x NP panels. Every output element is a sequential sum over k, whatever R and NP,
// so the result does not depend on how rows and panels are tiled.
template <int R, int NP>
DANCELM_INLINE void tile(const LinearArgs& a, int row, int panel) {
  const int in = a.W->in(), out = a.W->out();
  const float* X = a.X + static_cast<long>(row) * in;
  const float* P[NP];
  for (int j = 0; j < NP; ++j) P[j] = a.W->panel(panel + j);
  Lanes acc[R][NP];
#pragma GCC unroll 8
  for (int r = 0; r < R; ++r)
#pragma GCC unroll 4
    for (int j = 0; j < NP; ++j) acc[r][j] = Lanes{};
#pragma GCC unroll 2
  for (int k = 0; k < in; ++k) {
    Lanes w[NP];
#pragma GCC unroll 4
    for (int j = 0; j < NP; ++j) {
      __builtin_prefetch(P[j] + static_cast<long>(k + kPrefetchSteps) * kPanel);
      simd::load(w[j], P[j] + static_cast<long>(k) * kPanel);
    }
#pragma GCC unroll 8
    for (int r = 0; r < R; ++r) {
      const float x = X[static_cast<long>(r) * in + k];
#pragma GCC unroll 4
      for (int j = 0; j < NP; ++j) acc[r][j] += x * w[j];
    }
  }
  for (int j = 0; j < NP; ++j) {
    const int o0 = (panel + j) * kPanel;
    const int valid = std::min(kPanel, out - o0);
    for (int r = 0; r < R; ++r) {
      float* y = a.Y + static_cast<long>(row + r) * out + o0;
      for (int i = 0; i < valid; ++i) {
        const float v = acc[r][j][i] + (a.bias ? a.bias[o0 + i] : 0.0f);
        y[i] = a.accumulate ? y[i] + v : v;
      }
    }
  }
}

template <int R, int NP>
DANCELM_INLINE void tile_panels(const LinearArgs& a, int row, int panel, int np) {
  if constexpr (NP > 1) {
    if (np < NP) return tile_panels<R, NP - 1>(a, row, panel, np);
  }
  tile<R, NP>(a, row, panel);
}

template <int R, class Tiles>
DANCELM_INLINE void tile_rows(const LinearArgs& a, int row, int rows, int panel, int np) {
  if constexpr (R > 1) {
    if (rows < R) return tile_rows<R - 1, Tiles>(a, row, rows, panel, np);
  }
  tile_panels<R, Tiles::kPanels>(a, row, panel, np);
}

// Panels [p_begin, p_end) for all rows.
template <class Tiles>
DANCELM_INLINE void linear_panels(const LinearArgs& a, int p_begin, int p_end) {
  for (int p = p_begin; p < p_end; p += Tiles::kPanels) {
    const int np = std::min(Tiles::kPanels, p_end - p);
    for (int r = 0; r < a.rows; r += Tiles::kRows)
      tile_rows<Tiles::kRows, Tiles>(a, r, std::min(Tiles::kRows, a.rows - r), p, np);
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
void linear_base(const LinearArgs& a, int p0, int p1) {
  linear_panels<simd::BaseTiles>(a, p0, p1);
}

using LinearFn = void (*)(const LinearArgs&, int, int);

LinearFn linear_fn() {
  static const LinearFn fn = [] {
#ifdef DANCELM_X86_VARIANTS
    switch (simd::variant()) {
      case simd::Variant::kAvx512: return &linear_avx512;
      case simd::Variant::kAvx2: return &linear_avx2;
      case simd::Variant::kBase: break;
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

void linear(const float* X, int rows, int in, const float* W, const float* bias, int out,
            float* Y, bool accumulate, int threads) {
  linear(X, rows, PackedMatrix(W, out, in), bias, Y, accumulate, threads);
}

}  // namespace dancelm::kernels
