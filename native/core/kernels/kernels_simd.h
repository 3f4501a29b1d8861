// Internal to the kernels (kernels_*.cpp): a 16-float vector type, its loads, stores and
// elementwise exp/erf, the compiled variants and their register tile sizes.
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

// e^x elementwise, within 2 ulp (Cephes' expf: Cody-Waite reduction to |r| <= ln2/2 and a
// degree-6 polynomial); 0 below -87.3 (and for -inf), clamped at 88.
DANCELM_INLINE void exp_in_place(Lanes& x) {
  const Lanes low = (Lanes{} + -87.33654f), high = (Lanes{} + 88.0f);
  const IntLanes underflow = x < low;
  Lanes v = x > high ? high : x;
  v = underflow ? (Lanes{} + -87.0f) : v;
  const Lanes shifter = (Lanes{} + 12582912.0f);  // 1.5 * 2^23: adding it rounds to an integer
  Lanes n = v * 1.44269504088896341f + shifter;
  n = n - shifter;
  Lanes r = v - n * 0.693359375f;
  r = r - n * -2.12194440e-4f;
  Lanes p = (Lanes{} + 1.9875691500e-4f);
  p = p * r + 1.3981999507e-3f;
  p = p * r + 8.3334519073e-3f;
  p = p * r + 4.1665795894e-2f;
  p = p * r + 1.6666665459e-1f;
  p = p * r + 5.0000001201e-1f;
  const Lanes y = p * (r * r) + r + 1.0f;
  const IntLanes bits = (__builtin_convertvector(n, IntLanes) + 127) << 23;
  Lanes scale;
  std::memcpy(&scale, &bits, sizeof scale);
  x = underflow ? Lanes{} : y * scale;
}

// erf elementwise: Abramowitz & Stegun 7.1.26 (absolute error 1.5e-7), the formula of
// PyTorch's vectorised CPU erf, so GELU agrees with the reference to rounding.
DANCELM_INLINE void erf_in_place(Lanes& x) {
  IntLanes bits;
  std::memcpy(&bits, &x, sizeof bits);
  const IntLanes sign = bits & static_cast<int>(0x80000000u);
  const IntLanes abs_bits = bits & 0x7fffffff;
  Lanes a;
  std::memcpy(&a, &abs_bits, sizeof a);
  const Lanes t = 1.0f / (a * 0.3275911f + 1.0f);
  Lanes p = (Lanes{} + 1.061405429f);
  p = p * t - 1.453152027f;
  p = p * t + 1.421413741f;
  p = p * t - 0.284496736f;
  p = p * t + 0.254829592f;
  p = p * t;
  Lanes e = -(a * a);
  exp_in_place(e);
  const Lanes r = 1.0f - p * e;
  IntLanes r_bits;
  std::memcpy(&r_bits, &r, sizeof r_bits);
  r_bits |= sign;
  std::memcpy(&x, &r_bits, sizeof x);
}

// Register tiles per variant. Linear: kRows rows x kPanels panels of accumulators (AVX-512:
// 24 of its 32 zmm registers). Attention: kQueryRows rows x kKeyLanes lanes of 16 keys for
// the scores, kQueryRows rows x up to 4 lanes of 16 dimensions for the weighted values.
struct Avx512Tiles {
  static constexpr int kRows = 6, kPanels = 4, kQueryRows = 4, kKeyLanes = 4;
};
struct Avx2Tiles {  // 16 ymm registers; a Lanes is two of them
  static constexpr int kRows = 3, kPanels = 2, kQueryRows = 2, kKeyLanes = 2;
};
struct BaseTiles {  // 16 xmm registers; a Lanes is four of them
  static constexpr int kRows = 2, kPanels = 1, kQueryRows = 1, kKeyLanes = 2;
};
constexpr int kMaxQueryRows = 4;

enum class Variant { kBase, kAvx2, kAvx512 };
// The best variant this processor supports, or the one DANCELM_KERNELS names (when the
// processor supports it). Decided once.
Variant variant();

}  // namespace dancelm::kernels::simd
