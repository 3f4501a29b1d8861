// The per-bin log-probabilities of a discretised mixture of logistics (kernels.h), vectorised:
// the arithmetic that can reach the hundreds (the logistic's argument, the sums of terms) in
// double, and only the bounded transcendental terms in float SIMD: the stable log sigmoid's
// correction log(1 + e^-|x|) lies in [0, log 2] and the log-sum-exp's log(sum) in
// [0, log K], so float's absolute error (about 1e-7) stays far below the 1e-4 parity,
// whereas std::log1p/std::exp in double cost most of a generated frame.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "kernels/kernels.h"
#include "kernels/kernels_simd.h"

namespace dancelm::kernels {

using simd::IntLanes;
using simd::Lanes;

namespace {

// a < b elementwise as a lane mask (all ones or all zeros), from the sign of a - b (exact for
// finite and infinite values: a - b is never 0 for a != b). GCC turns comparisons, and ?:,
// of vector types wider than the registers into lane-by-lane loops on AVX2; these compile to
// a subtraction and a shift.
DANCELM_INLINE void less(IntLanes& mask, const Lanes& a, const Lanes& b) {
  const Lanes d = a - b;
  std::memcpy(&mask, &d, sizeof mask);
  mask = mask >> 31;
}

// out = mask ? a : b elementwise, in bit operations. (Results through a reference: vectors
// returned by value change the ABI between the variants.)
DANCELM_INLINE void select(Lanes& out, const IntLanes& mask, const Lanes& a, const Lanes& b) {
  IntLanes ia, ib;
  std::memcpy(&ia, &a, sizeof ia);
  std::memcpy(&ib, &b, sizeof ib);
  const IntLanes r = (mask & ia) | (~mask & ib);
  std::memcpy(&out, &r, sizeof out);
}

// e^x elementwise: simd::exp_in_place's reduction and polynomial (within 2 ulp; 0 below
// -87.3, clamped at 88) with its range checks through less() and select().
DANCELM_INLINE void exp_lanes(Lanes& x) {
  const Lanes low = (Lanes{} + -87.33654f), high = (Lanes{} + 88.0f);
  IntLanes underflow, overflow;
  less(underflow, x, low);
  less(overflow, high, x);
  Lanes v;
  select(v, overflow, high, x);
  select(v, underflow, Lanes{} + -87.0f, v);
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
  select(x, underflow, Lanes{}, y * scale);
}

// log x elementwise for x > 0 (Cephes' logf: x = 2^e m with m in [sqrt(1/2), sqrt 2), then
// log(1 + f) = f - f^2/2 + f^3 P(f)); within 2 ulp of log for normal x. 0 gives a large
// negative value, never NaN (the callers pass x >= 1).
DANCELM_INLINE void log_in_place(Lanes& x) {
  IntLanes bits;
  std::memcpy(&bits, &x, sizeof bits);
  IntLanes e = ((bits >> 23) & 0xff) - 126;
  bits = (bits & 0x807fffff) | 0x3f000000;  // the mantissa as m in [0.5, 1)
  Lanes m;
  std::memcpy(&m, &bits, sizeof m);
  IntLanes small;
  less(small, m, Lanes{} + 0.70710678118654752f);
  e = e + small;  // small lanes are -1
  Lanes f;
  select(f, small, m + m - 1.0f, m - 1.0f);
  const Lanes z = f * f;
  Lanes p = (Lanes{} + 7.0376836292e-2f);
  p = p * f - 1.1514610310e-1f;
  p = p * f + 1.1676998740e-1f;
  p = p * f - 1.2420140846e-1f;
  p = p * f + 1.4249322787e-1f;
  p = p * f - 1.6668057665e-1f;
  p = p * f + 2.0000714765e-1f;
  p = p * f - 2.4999993993e-1f;
  p = p * f + 3.3333331174e-1f;
  const Lanes ef = __builtin_convertvector(e, Lanes);
  Lanes y = f * (z * p) - 0.5f * z;
  y = y + ef * -2.12194440e-4f;
  x = (f + y) + ef * 0.693359375f;
}

// x = log(1 + e^-x) for x >= 0.
DANCELM_INLINE void softplus_neg_in_place(Lanes& x) {
  x = -x;
  exp_lanes(x);
  x = x + 1.0f;
  log_in_place(x);
}

// Over n floats, n padded to whole lanes. (Plain loops, not a lambda: a lambda's body would
// be compiled for the baseline instruction set, not the variant's.)
DANCELM_INLINE void softplus_neg_over(float* v, int n) {
  for (int i = 0; i < n; i += simd::kLanes) {
    Lanes x;
    simd::load(x, v + i);
    softplus_neg_in_place(x);
    simd::store(v + i, x);
  }
}
DANCELM_INLINE void log_over(float* v, int n) {
  for (int i = 0; i < n; i += simd::kLanes) {
    Lanes x;
    simd::load(x, v + i);
    log_in_place(x);
    simd::store(v + i, x);
  }
}

// Eight doubles as one value (two ymm registers in the AVX2 variant), for the arithmetic
// that stays double; comparisons through sign bits, as for Lanes (kernels_simd.h).
typedef double DLanes __attribute__((vector_size(8 * sizeof(double))));
typedef long long DMask __attribute__((vector_size(8 * sizeof(long long))));
typedef float HalfLanes __attribute__((vector_size(8 * sizeof(float))));
constexpr int kD = 8;

DANCELM_INLINE void load(DLanes& v, const double* p) { std::memcpy(&v, p, sizeof v); }
DANCELM_INLINE void store(double* p, const DLanes& v) { std::memcpy(p, &v, sizeof v); }
// The lanes of v where `mask` (all ones or zeros per lane) is set, else 0.
DANCELM_INLINE void keep(DLanes& v, const DMask& mask) {
  DMask b;
  std::memcpy(&b, &v, sizeof b);
  b &= mask;
  std::memcpy(&v, &b, sizeof v);
}
DANCELM_INLINE void sign_mask(DMask& m, const DLanes& v) {  // all ones where v < 0 (or -0)
  std::memcpy(&m, &v, sizeof m);
  m = m >> 63;
}
// v = min(v, hi) (NaN stays NaN or becomes hi): the values converted to float stay in its
// range (converting a larger double is undefined), where the terms are already 0 or -inf.
DANCELM_INLINE void clamp_above(DLanes& v, double hi) {
  DMask below;
  sign_mask(below, v - hi);
  DLanes high = DLanes{} + hi;
  keep(v, below);
  keep(high, ~below);
  v = v + high;
}
// Eight doubles to floats at p, and back.
DANCELM_INLINE void store_floats(float* p, const DLanes& v) {
  const HalfLanes h = __builtin_convertvector(v, HalfLanes);
  std::memcpy(p, &h, sizeof h);
}
DANCELM_INLINE void load_floats(DLanes& v, const float* p) {
  HalfLanes h;
  std::memcpy(&h, p, sizeof h);
  v = __builtin_convertvector(h, DLanes);
}

int padded(int n) { return (n + simd::kLanes - 1) / simd::kLanes * simd::kLanes; }

struct Scratch {
  std::vector<double> index, x, upper, terms, top;
  std::vector<float> f;
};

DANCELM_INLINE void mixture_bins(const LogisticComponent* comps, int K, int B, double* out) {
  static thread_local Scratch s;
  // Boundaries j = 0 .. B (x_j = (j - mu) / s; 0 and B unused) and bins b = 0 .. B - 1, both
  // padded to whole lanes plus one lane (bin b reads boundary b + 1).
  const int n = padded(B + 1);
  if (static_cast<int>(s.index.size()) < n) {
    s.index.resize(n);
    for (int j = 0; j < n; ++j) s.index[j] = j;
  }
  s.x.resize(n);
  s.upper.resize(n + kD);
  s.terms.resize(static_cast<size_t>(K) * n);
  s.top.resize(n);
  s.f.resize(n);
  double* x = s.x.data();
  double* u = s.upper.data();
  float* f = s.f.data();
  store(u + n, DLanes{});
  for (int k = 0; k < K; ++k) {
    const LogisticComponent& c = comps[k];
    // log sigma(x_j) at every boundary, once: bin b's upper term is boundary b + 1's, its
    // lower term log sigma(-x_b) = log sigma(x_b) - x_b. log sigma(x) = min(x, 0) -
    // log(1 + e^-|x|), the second term in float.
    for (int j = 0; j < n; j += kD) {
      DLanes v;
      load(v, s.index.data() + j);
      v = (v - c.mu) * c.inv_s;
      store(x + j, v);
      DMask abs_bits;
      std::memcpy(&abs_bits, &v, sizeof abs_bits);
      abs_bits &= 0x7fffffffffffffffLL;
      DLanes a;
      std::memcpy(&a, &abs_bits, sizeof a);
      clamp_above(a, 100.0);  // log(1 + e^-100) is 0 in float
      store_floats(f + j, a);
    }
    softplus_neg_over(f, n);
    for (int j = 0; j < n; j += kD) {
      DLanes v, tail;
      load(v, x + j);
      load_floats(tail, f + j);
      DMask negative;
      sign_mask(negative, v);
      keep(v, negative);
      store(u + j, v - tail);
    }
    double* t = s.terms.data() + static_cast<size_t>(k) * n;
    for (int b = 0; b < n; b += kD) {  // the middle bins' formula, the edges mended below
      DLanes ub, ub1, xb;
      load(ub, u + b);
      load(ub1, u + b + 1);
      load(xb, x + b);
      store(t + b, c.log_w + ub1 + (ub - xb) + c.width);
    }
    t[0] = B > 1 ? c.log_w + u[1] : c.log_w;
    if (B > 1) t[B - 1] = c.log_w + (u[B - 1] - x[B - 1]);
  }
  if (K == 1) {
    std::copy(s.terms.begin(), s.terms.begin() + B, out);
    return;
  }
  // log sum_k exp(terms): the largest term plus log(sum of e^(term - largest)), a sum in
  // [1, K] whose exponentials and log are bounded, so float.
  double* top = s.top.data();
  std::copy(s.terms.begin(), s.terms.begin() + n, top);
  for (int k = 1; k < K; ++k) {
    const double* t = s.terms.data() + static_cast<size_t>(k) * n;
    for (int b = 0; b < n; b += kD) {
      DLanes a, v;
      load(a, top + b);
      load(v, t + b);
      DMask a_less;
      sign_mask(a_less, a - v);  // a < v (exact: a - v is never 0 for a != v)
      DLanes from_v = v, from_a = a;
      keep(from_v, a_less);
      keep(from_a, ~a_less);
      store(top + b, from_v + from_a);
    }
  }
  float* sum = f;
  for (int b = 0; b < n; b += simd::kLanes) simd::store(sum + b, Lanes{});
  for (int k = 0; k < K; ++k) {
    const double* t = s.terms.data() + static_cast<size_t>(k) * n;
    for (int b = 0; b < n; b += simd::kLanes) {
      float d[simd::kLanes];
      for (int h = 0; h < simd::kLanes; h += kD) {
        DLanes tv, tp;
        load(tv, t + b + h);
        load(tp, top + b + h);
        DLanes below = tp - tv;     // >= 0
        clamp_above(below, 100.0);  // e^-100 is 0 in float
        store_floats(d + h, -below);
      }
      Lanes e, acc;
      simd::load(e, d);
      exp_lanes(e);
      simd::load(acc, sum + b);
      simd::store(sum + b, acc + e);
    }
  }
  log_over(sum, n);
  for (int b = 0; b < B; ++b) out[b] = top[b] + sum[b];
}

DANCELM_INLINE void exp_range(float* x, long n) {
  long i = 0;
  for (; i + simd::kLanes <= n; i += simd::kLanes) {
    Lanes v;
    simd::load(v, x + i);
    exp_lanes(v);
    simd::store(x + i, v);
  }
  if (i < n) {
    float tail[simd::kLanes] = {};
    std::memcpy(tail, x + i, (n - i) * sizeof(float));
    Lanes v;
    simd::load(v, tail);
    exp_lanes(v);
    simd::store(tail, v);
    std::memcpy(x + i, tail, (n - i) * sizeof(float));
  }
}

#ifdef DANCELM_X86_VARIANTS
DANCELM_TARGET_AVX512 void mixture_avx512(const LogisticComponent* c, int K, int B, double* o) {
  mixture_bins(c, K, B, o);
}
DANCELM_TARGET_AVX2 void mixture_avx2(const LogisticComponent* c, int K, int B, double* o) {
  mixture_bins(c, K, B, o);
}
DANCELM_TARGET_AVX512 void exp_avx512(float* x, long n) { exp_range(x, n); }
DANCELM_TARGET_AVX2 void exp_avx2(float* x, long n) { exp_range(x, n); }
#endif
void mixture_base(const LogisticComponent* c, int K, int B, double* o) { mixture_bins(c, K, B, o); }
void exp_base(float* x, long n) { exp_range(x, n); }

}  // namespace

void logistic_mixture_log_probs(const LogisticComponent* components, int K, int bins, double* out) {
  if (K <= 0 || bins <= 0) return;
  using Fn = void (*)(const LogisticComponent*, int, int, double*);
  static const Fn fn = [] {
#ifdef DANCELM_X86_VARIANTS
    switch (simd::variant()) {
      case simd::Variant::kAvx512:
        return &mixture_avx512;
      case simd::Variant::kAvx2:
        return &mixture_avx2;
      case simd::Variant::kBase:
        break;
    }
#endif
    return &mixture_base;
  }();
  fn(components, K, bins, out);
}

void exp_in_place(float* x, long n) {
  using Fn = void (*)(float*, long);
  static const Fn fn = [] {
#ifdef DANCELM_X86_VARIANTS
    switch (simd::variant()) {
      case simd::Variant::kAvx512:
        return &exp_avx512;
      case simd::Variant::kAvx2:
        return &exp_avx2;
      case simd::Variant::kBase:
        break;
    }
#endif
    return &exp_base;
  }();
  fn(x, n);
}

}  // namespace dancelm::kernels
