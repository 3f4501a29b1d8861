// The choice of compiled variant, and the elementwise kernels (LayerNorm, GELU).
#include "kernels/kernels.h"

#include <cmath>
#include <cstdlib>
#include <cstring>

#include "kernels/kernels_simd.h"

namespace dancelm::kernels {

namespace simd {

Variant variant() {
  static const Variant chosen = [] {
    Variant best = Variant::kBase;
#ifdef DANCELM_X86_VARIANTS
    __builtin_cpu_init();
    if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) best = Variant::kAvx2;
    if (__builtin_cpu_supports("avx512f")) best = Variant::kAvx512;
#endif
    // A lesser variant may be asked for (tests of the other code paths); never a better one.
    if (const char* want = std::getenv("DANCELM_KERNELS")) {
      if (std::strcmp(want, "base") == 0) return Variant::kBase;
      if (std::strcmp(want, "avx2") == 0 && best != Variant::kBase) return Variant::kAvx2;
    }
    return best;
  }();
  return chosen;
}

}  // namespace simd

const char* instruction_set() {
  switch (simd::variant()) {
    case simd::Variant::kAvx512:
      return "avx512";
    case simd::Variant::kAvx2:
      return "avx2";
    case simd::Variant::kBase:
      break;
  }
  return "base";
}

void layer_norm(const float* X, int rows, int n, const float* weight, const float* bias, float* Y,
                float eps) {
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

namespace {

// One register of the variant at a time (simd::Reg): erf's exp on a whole Lanes would be
// lowered through the stack in the AVX2 variant.
template <int S>
DANCELM_INLINE void gelu_reg(typename simd::Reg<S>::F& x) {
  typename simd::Reg<S>::F e = x * 0.70710678118654752f;
  simd::erf_reg<S>(e);
  x = 0.5f * x * (1.0f + e);
}

template <int S>
DANCELM_INLINE void gelu_range(float* x, long begin, long end) {
  typedef typename simd::Reg<S>::F F;
  constexpr int kW = simd::Reg<S>::kWidth;
  long i = begin;
  for (; i + kW <= end; i += kW) {
    F v;
    std::memcpy(&v, x + i, sizeof v);
    gelu_reg<S>(v);
    std::memcpy(x + i, &v, sizeof v);
  }
  if (i < end) {  // the tail through a padded vector
    float tail[kW] = {};
    std::memcpy(tail, x + i, (end - i) * sizeof(float));
    F v;
    std::memcpy(&v, tail, sizeof v);
    gelu_reg<S>(v);
    std::memcpy(tail, &v, sizeof v);
    std::memcpy(x + i, tail, (end - i) * sizeof(float));
  }
}

#ifdef DANCELM_X86_VARIANTS
DANCELM_TARGET_AVX512 void gelu_avx512(float* x, long b, long e) {
  gelu_range<simd::Avx512Tiles::kSplit>(x, b, e);
}
DANCELM_TARGET_AVX2 void gelu_avx2(float* x, long b, long e) {
  gelu_range<simd::Avx2Tiles::kSplit>(x, b, e);
}
#endif
void gelu_base(float* x, long b, long e) { gelu_range<simd::BaseTiles::kSplit>(x, b, e); }

using GeluFn = void (*)(float*, long, long);

GeluFn gelu_fn() {
  static const GeluFn fn = [] {
#ifdef DANCELM_X86_VARIANTS
    switch (simd::variant()) {
      case simd::Variant::kAvx512:
        return &gelu_avx512;
      case simd::Variant::kAvx2:
        return &gelu_avx2;
      case simd::Variant::kBase:
        break;
    }
#endif
    return &gelu_base;
  }();
  return fn;
}

}  // namespace

void gelu(float* x, long n, int threads) {
  const GeluFn fn = gelu_fn();
  const int nt = n < 65536 ? 1 : threads;
  if (nt <= 1) return fn(x, 0, n);
  // Blocks of whole vectors, so that no element's result depends on the split.
  constexpr long kBlock = 4096;
  const long blocks = (n + kBlock - 1) / kBlock;
#pragma omp parallel for num_threads(nt) schedule(static)
  for (long b = 0; b < blocks; ++b)
    fn(x, b * kBlock, b * kBlock + kBlock < n ? b * kBlock + kBlock : n);
}

}  // namespace dancelm::kernels
