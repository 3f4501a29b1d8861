// Internal to the kernels (kernels_*.cpp): a 16-float vector type, its loads, stores, the
// one-register vectors of each variant and their elementwise exp/erf, the compiled variants
// and their register tile sizes.
#pragma once
#include <cstring>

namespace dancelm::kernels::simd {

#if defined(__GNUC__)
// The helpers must be inlined into each variant's entry function to be compiled for its
// instruction set; left as calls they would run the baseline (SSE2) code.
#define DANCELM_INLINE [[gnu::always_inline]] inline
#else
#define DANCELM_INLINE inline
#endif

#if defined(__GNUC__) && defined(__x86_64__)
#define DANCELM_X86_VARIANTS 1
#define DANCELM_TARGET_AVX512 __attribute__((target("avx512f")))
#define DANCELM_TARGET_AVX2 __attribute__((target("avx2,fma")))
#endif

constexpr int kLanes = 16;
// 16 floats as one value: a zmm register in the AVX-512 variant, two ymm in the AVX2 one,
// four xmm in the baseline. Passed by reference: vectors passed by value change the ABI
// between the variants (-Wpsabi).
typedef float Lanes __attribute__((vector_size(kLanes * sizeof(float))));
typedef int IntLanes __attribute__((vector_size(kLanes * sizeof(int))));

DANCELM_INLINE void load(Lanes& v, const float* p) { std::memcpy(&v, p, sizeof v); }
DANCELM_INLINE void store(float* p, const Lanes& v) { std::memcpy(p, &v, sizeof v); }

// A fixed tree of halvings, so that a sum never depends on anything but its inputs.
DANCELM_INLINE float sum(const Lanes& v) {
  typedef float Half __attribute__((vector_size(8 * sizeof(float))));
  typedef float Quarter __attribute__((vector_size(4 * sizeof(float))));
  const Half h = __builtin_shufflevector(v, v, 0, 1, 2, 3, 4, 5, 6, 7) +
                 __builtin_shufflevector(v, v, 8, 9, 10, 11, 12, 13, 14, 15);
  const Quarter q =
      __builtin_shufflevector(h, h, 0, 1, 2, 3) + __builtin_shufflevector(h, h, 4, 5, 6, 7);
  return (q[0] + q[2]) + (q[1] + q[3]);
}

DANCELM_INLINE float max(const Lanes& v) {
  float m = v[0];
  for (int i = 1; i < kLanes; ++i) m = v[i] > m ? v[i] : m;
  return m;
}

// One register of a variant: 16 / S floats (S = a Tiles' kSplit: 1 zmm, 2 ymm, 4 xmm). The
// kernels' inner loops work on these: GCC lowers a 64-byte vector type (Lanes) in code
// compiled for AVX2 through the stack, and turns comparisons and ?: of vector types wider
// than a register into lane-by-lane loops, both many times slower.
template <int S>
struct Reg {
  static constexpr int kWidth = kLanes / S;
  typedef float F __attribute__((vector_size(kWidth * sizeof(float))));
  typedef int I __attribute__((vector_size(kWidth * sizeof(int))));
};

// a < b elementwise as a lane mask (all ones or all zeros), from the sign of a - b (exact for
// finite and infinite values: a - b is never 0 for a != b).
template <int S>
DANCELM_INLINE void less(typename Reg<S>::I& mask, const typename Reg<S>::F& a,
                         const typename Reg<S>::F& b) {
  const typename Reg<S>::F d = a - b;
  std::memcpy(&mask, &d, sizeof mask);
  mask = mask >> 31;
}

// out = mask ? a : b elementwise, in bit operations.
template <int S>
DANCELM_INLINE void select(typename Reg<S>::F& out, const typename Reg<S>::I& mask,
                           const typename Reg<S>::F& a, const typename Reg<S>::F& b) {
  typename Reg<S>::I ia, ib;
  std::memcpy(&ia, &a, sizeof ia);
  std::memcpy(&ib, &b, sizeof ib);
  const typename Reg<S>::I r = (mask & ia) | (~mask & ib);
  std::memcpy(&out, &r, sizeof out);
}

// e^x elementwise, within 2 ulp (Cephes' expf: Cody-Waite reduction to |r| <= ln2/2 and a
// degree-6 polynomial); 0 below -87.3 (and for -inf), clamped at 88.
template <int S>
DANCELM_INLINE void exp_reg(typename Reg<S>::F& x) {
  typedef typename Reg<S>::F F;
  typedef typename Reg<S>::I I;
  const F low = (F{} + -87.33654f), high = (F{} + 88.0f);
  I underflow, overflow;
  less<S>(underflow, x, low);
  less<S>(overflow, high, x);
  F v;
  select<S>(v, overflow, high, x);
  select<S>(v, underflow, F{} + -87.0f, v);
  const F shifter = (F{} + 12582912.0f);  // 1.5 * 2^23: adding it rounds to an integer
  F n = v * 1.44269504088896341f + shifter;
  n = n - shifter;
  F r = v - n * 0.693359375f;
  r = r - n * -2.12194440e-4f;
  F p = (F{} + 1.9875691500e-4f);
  p = p * r + 1.3981999507e-3f;
  p = p * r + 8.3334519073e-3f;
  p = p * r + 4.1665795894e-2f;
  p = p * r + 1.6666665459e-1f;
  p = p * r + 5.0000001201e-1f;
  const F y = p * (r * r) + r + 1.0f;
  const I bits = (__builtin_convertvector(n, I) + 127) << 23;
  F scale;
  std::memcpy(&scale, &bits, sizeof scale);
  select<S>(x, underflow, F{}, y * scale);
}

// erf elementwise: Abramowitz & Stegun 7.1.26 (absolute error 1.5e-7), the formula of
// PyTorch's vectorised CPU erf, so GELU agrees with the reference to rounding.
template <int S>
DANCELM_INLINE void erf_reg(typename Reg<S>::F& x) {
  typedef typename Reg<S>::F F;
  typedef typename Reg<S>::I I;
  I bits;
  std::memcpy(&bits, &x, sizeof bits);
  const I sign = bits & static_cast<int>(0x80000000u);
  const I abs_bits = bits & 0x7fffffff;
  F a;
  std::memcpy(&a, &abs_bits, sizeof a);
  const F t = 1.0f / (a * 0.3275911f + 1.0f);
  F p = (F{} + 1.061405429f);
  p = p * t - 1.453152027f;
  p = p * t + 1.421413741f;
  p = p * t - 0.284496736f;
  p = p * t + 0.254829592f;
  p = p * t;
  F e = -(a * a);
  exp_reg<S>(e);
  const F r = 1.0f - p * e;
  I r_bits;
  std::memcpy(&r_bits, &r, sizeof r_bits);
  r_bits |= sign;
  std::memcpy(&x, &r_bits, sizeof x);
}

// The same on a whole Lanes, register by register.
template <int S>
DANCELM_INLINE void exp_in_place(Lanes& x) {
  typename Reg<S>::F part[S];
  std::memcpy(part, &x, sizeof part);
  for (int h = 0; h < S; ++h) exp_reg<S>(part[h]);
  std::memcpy(&x, part, sizeof part);
}

// Register tiles per variant. Linear: kRows rows x kPanels panels of accumulators (AVX-512:
// 24 of its 32 zmm registers), each panel held as kSplit registers of 16 / kSplit floats
// (kernels_linear.cpp). Attention: kQueryRows rows x kKeyLanes lanes of 16 keys for the
// scores, kQueryRows rows x up to 4 lanes of 16 dimensions for the weighted values.
struct Avx512Tiles {
  static constexpr int kRows = 6, kPanels = 4, kSplit = 1, kQueryRows = 4, kKeyLanes = 4;
};
// 16 ymm registers: linear 4 x 1 panels of 2 ymm (8 accumulators), measured on an AVX2 EPYC
// core against 2 x 2 and 6 x 1: 59 GFLOP/s at 192 x 256 -> 1024 (2 x 2: 50).
struct Avx2Tiles {
  static constexpr int kRows = 4, kPanels = 1, kSplit = 2, kQueryRows = 2, kKeyLanes = 2;
};
struct BaseTiles {  // 16 xmm registers; a Lanes is four of them
  static constexpr int kRows = 2, kPanels = 1, kSplit = 4, kQueryRows = 1, kKeyLanes = 2;
};
constexpr int kMaxQueryRows = 4;

enum class Variant { kBase, kAvx2, kAvx512 };
// The best variant this processor supports, or the one DANCELM_KERNELS names (when the
// processor supports it). Decided once.
Variant variant();

}  // namespace dancelm::kernels::simd
