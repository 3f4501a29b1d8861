// The numeric kernels of the native transformer, fp32. The matrix product is the one the
// decoding speed depends on: it is compiled for AVX-512, AVX2+FMA and plain x86-64 and the
// best one is picked at load time (GCC target_clones), because the project is built
// without -march flags so that one build runs on every machine.
#pragma once

namespace dancelm::kernels {

// Y[r][o] (+)= sum_k X[r][k] * W[o][k] + bias[o], for r < rows, o < out.
// X is rows x in, W is out x in (PyTorch's nn.Linear layout), Y is rows x out, all
// row-major and dense. bias may be null. With accumulate, adds to Y (residual connection).
// Parallel over output features with `threads` OpenMP threads; every Y element is summed
// by one thread in a fixed order, so results do not depend on the thread count.
void linear(const float* X, int rows, int in, const float* W, const float* bias, int out,
            float* Y, bool accumulate, int threads);

// Y[r] = (X[r] - mean) / sqrt(var + eps) * weight + bias, per row of width n.
void layer_norm(const float* X, int rows, int n, const float* weight, const float* bias,
                float* Y, float eps = 1e-5f);

// In place: x = 0.5 x (1 + erf(x / sqrt 2)), PyTorch's exact GELU.
void gelu(float* x, long n, int threads);

// One query row of causal attention for one head: softmax(q . k_p * scale) over positions
// p < count, then out = sum_p softmax_p v_p. Keys and values of position p start at
// keys + p * stride and values + p * stride; `scores` holds count floats of scratch.
void attend(const float* q, const float* keys, const float* values, long stride, int count,
            int head_dim, float scale, float* scores, float* out);

float dot(const float* a, const float* b, int n);
// y += a * x
void axpy(float a, const float* x, float* y, int n);

}  // namespace dancelm::kernels
