// The numeric kernels of the native transformer, fp32.
//
// Speed: the matrix product and the attention are compiled three times, for AVX-512,
// AVX2+FMA and plain x86-64, and the best one the processor supports is picked once at
// load time (the project is built without -march flags so that one build runs on every
// machine). Each variant has its own register tile sizes, which is why this is a manual
// dispatch rather than GCC's target_clones. DANCELM_KERNELS=avx512|avx2|base in the
// environment forces a variant (for testing the others on a fast machine).
//
// Determinism: every output element is summed by one thread in a fixed order (a plain
// sequential sum over the inner dimension, attention over key positions in order) that
// does not depend on the thread count, the number of rows computed together, or where a
// row falls in a register tile. So results are bit-identical whatever the thread count and
// whatever the batch: a sequence's logits do not change when other sequences are decoded
// beside it, and a token's logits are the same in a long prefill or a single step.
#pragma once
#include <cstddef>
#include <cstdint>

#include "base/aligned.h"

namespace dancelm::kernels {

// Which compiled variant runs: "avx512", "avx2" or "base".
const char* instruction_set();

// Outputs per weight panel: one AVX-512 register of floats.
constexpr int kPanel = 16;

// How packed weights are stored. fp32 is the reference; bf16 (an explicit option) halves
// the bytes a decoding step reads, with the products still summed in fp32: the result is
// exactly the fp32 result for weights rounded to bf16 (round_to_bf16).
enum class Precision { kFp32, kBf16 };

// The float nearest to x with a bf16 mantissa (ties to even), as torch's .bfloat16().
float round_to_bf16(float x);

// A weight matrix W (out x in, PyTorch's nn.Linear layout) repacked for the kernels:
// panels of kPanel output features, each stored k-major (in x kPanel, the kPanel weights
// of one input feature together), the last panel padded with zeros. A matrix-vector
// product then streams every panel front to back once, and a matrix product broadcasts
// one input value against a whole register of weights, without any horizontal sums.
class PackedMatrix {
 public:
  PackedMatrix() = default;
  PackedMatrix(const float* W, int out, int in, Precision precision = Precision::kFp32);
  int out() const { return out_; }
  int in() const { return in_; }
  Precision precision() const { return precision_; }
  int panels() const { return (out_ + kPanel - 1) / kPanel; }
  const float* panel(int p) const { return fp32_.data() + panel_offset(p); }
  const uint16_t* panel_bf16(int p) const { return bf16_.data() + panel_offset(p); }
  size_t bytes() const { return fp32_.size() * sizeof(float) + bf16_.size() * sizeof(uint16_t); }

 private:
  size_t panel_offset(int p) const { return static_cast<size_t>(p) * in_ * kPanel; }
  int out_ = 0, in_ = 0;
  Precision precision_ = Precision::kFp32;
  AlignedFloats fp32_;
  std::vector<uint16_t, AlignedAllocator<uint16_t>> bf16_;
};

// Y[r][o] (+)= sum_k X[r][k] * W[o][k] + bias[o], for r < rows, o < W.out().
// X is rows x W.in(), Y is rows x W.out(), row-major and dense. bias may be null. With
// accumulate, adds to Y (residual connection). Parallel over output panels with up to
// `threads` OpenMP threads.
void linear(const float* X, int rows, const PackedMatrix& W, const float* bias, float* Y,
            bool accumulate, int threads);
// The same with W in nn.Linear layout (out x in), packed on each call (tests, one-offs).
void linear(const float* X, int rows, int in, const float* W, const float* bias, int out, float* Y,
            bool accumulate, int threads);

// Y[r] = (X[r] - mean) / sqrt(var + eps) * weight + bias, per row of width n.
void layer_norm(const float* X, int rows, int n, const float* weight, const float* bias, float* Y,
                float eps = 1e-5f);

// In place: x = 0.5 x (1 + erf(x / sqrt 2)), PyTorch's exact GELU, with the same erf
// approximation as PyTorch's vectorised CPU kernel (absolute error below 2e-7).
void gelu(float* x, long n, int threads);

// In place: x = e^x elementwise in float (within 2 ulp; 0 below -87.3), vectorised.
void exp_in_place(float* x, long n);

// One logistic of a discretised mixture over bins [b, b + 1) of the bin index (the edge
// bins taking the tails): its log weight, location (bin units), 1 / scale, and
// width = log(1 - e^(-1/s)), the middle bins' term.
struct LogisticComponent {
  double log_w, mu, inv_s, width;
};
// out[b] = log sum_k P_k(b) w_k for every bin b < bins (double[bins]). The arguments of the
// logistics and the sums are double; the bounded transcendental terms (the log sigmoid's
// log(1 + e^-|x|), the log-sum-exp's log of a sum in [1, K]) float: absolute error below
// 1e-6 however far in the tails.
void logistic_mixture_log_probs(const LogisticComponent* components, int K, int bins, double* out);

// Key positions a key tile holds: the attention reads keys in whole tiles, so the
// transposed key cache must have room for a multiple of this many positions.
constexpr int kKeyTile = 64;

// Causal attention of one head of one sequence for nq query rows at positions pos0 ..
// pos0 + nq - 1; row r attends positions 0 .. pos0 + r: out = softmax(q . k * scale) v.
// q row r starts at q + r * q_stride and out row r at out + r * out_stride (head_dim
// floats each). Keys are transposed: key p, dimension d at keys_t[d * key_stride + p],
// with key_stride a multiple of kKeyTile covering pos0 + nq positions. Value p starts at
// values + p * value_stride and holds head_dim floats then zeros up to a multiple of 16.
// `scratch` holds attention_scratch_floats(key_stride) floats.
void attention(const float* q, long q_stride, int nq, int pos0, const float* keys_t,
               long key_stride, const float* values, long value_stride, int head_dim, float scale,
               float* out, long out_stride, float* scratch);
size_t attention_scratch_floats(long key_stride);

}  // namespace dancelm::kernels
