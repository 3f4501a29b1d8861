// The packed matrix product and the tiled attention against plain double-precision
// references, and the determinism the kernels promise (kernels.h): a row's result does not
// depend on the thread count or on which rows are computed with it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "kernels/kernels.h"

using namespace dancelm;

namespace {

std::vector<float> wave(size_t n, float f, float phase = 0.0f) {
  std::vector<float> v(n);
  for (size_t i = 0; i < n; ++i) v[i] = std::sin(f * i + phase);
  return v;
}

}  // namespace

TEST(Kernels, PackedLinearMatchesANaiveProductOnAwkwardShapes) {
  for (int rows : {1, 2, 5, 7, 13})
    for (int in : {1, 37, 64})
      for (int out : {1, 19, 16, 100}) {
        const auto X = wave(rows * in, 0.3f), W = wave(out * in, 0.7f, 1.0f), b = wave(out, 0.5f);
        const kernels::PackedMatrix P(W.data(), out, in);
        std::vector<float> Y(rows * out, 0.5f);
        kernels::linear(X.data(), rows, P, b.data(), Y.data(), true, 2);
        for (int r = 0; r < rows; ++r)
          for (int o = 0; o < out; ++o) {
            double s = 0.5 + b[o];
            for (int k = 0; k < in; ++k) s += double(X[r * in + k]) * W[o * in + k];
            ASSERT_NEAR(Y[r * out + o], s, 1e-4) << rows << "x" << in << "->" << out;
          }
      }
}

TEST(Kernels, LinearIsBitIdenticalAcrossThreadsAndRowGrouping) {
  const int rows = 11, in = 300, out = 777;  // enough work for two threads
  const auto X = wave(rows * in, 0.11f), W = wave(out * in, 0.37f, 2.0f), b = wave(out, 0.9f);
  const kernels::PackedMatrix P(W.data(), out, in);
  std::vector<float> one(rows * out), two(rows * out), alone(out);
  kernels::linear(X.data(), rows, P, b.data(), one.data(), false, 1);
  kernels::linear(X.data(), rows, P, b.data(), two.data(), false, 2);
  EXPECT_EQ(one, two);
  for (int r = 0; r < rows; ++r) {
    kernels::linear(X.data() + r * in, 1, P, b.data(), alone.data(), false, 2);
    EXPECT_TRUE(std::equal(alone.begin(), alone.end(), one.begin() + r * out)) << "row " << r;
  }
}

namespace {

// Keys and values of `positions` positions in the layouts kernels::attention reads.
struct HeadCache {
  int hd, positions;
  long key_stride, value_stride;
  std::vector<float> keys, values, keys_t, values_padded;
  HeadCache(int head_dim, int n) : hd(head_dim), positions(n) {
    key_stride = (n + kernels::kKeyTile - 1) / kernels::kKeyTile * kernels::kKeyTile;
    value_stride = (hd + 15) / 16 * 16;
    keys = wave(static_cast<size_t>(n) * hd, 0.23f);
    values = wave(static_cast<size_t>(n) * hd, 0.41f, 0.5f);
    keys_t.assign(hd * key_stride, 7.0f);  // stale positions past n must not matter
    values_padded.assign(n * value_stride, 0.0f);
    for (int p = 0; p < n; ++p)
      for (int d = 0; d < hd; ++d) {
        keys_t[d * key_stride + p] = keys[p * hd + d];
        values_padded[p * value_stride + d] = values[p * hd + d];
      }
  }
  void attend(const float* q, int nq, int pos0, float scale, float* out) const {
    std::vector<float> scratch(kernels::attention_scratch_floats(key_stride));
    kernels::attention(q, hd, nq, pos0, keys_t.data(), key_stride, values_padded.data(),
                       value_stride, hd, scale, out, hd, scratch.data());
  }
};

}  // namespace

TEST(Kernels, AttentionMatchesANaiveSoftmaxAndRowsDoNotAffectEachOther) {
  for (int hd : {16, 24, 64, 80}) {
    const int positions = 150;
    const HeadCache cache(hd, positions);
    const float scale = 1.0f / std::sqrt(float(hd));
    for (int pos0 : {0, 37, 100}) {
      const int nq = positions - pos0;
      const auto q = wave(static_cast<size_t>(nq) * hd, 0.17f, 3.0f);
      std::vector<float> out(nq * hd), row(hd);
      cache.attend(q.data(), nq, pos0, scale, out.data());
      for (int r = 0; r < nq; ++r) {
        const int keys = pos0 + r + 1;
        std::vector<double> w(keys);
        double best = -1e300, total = 0.0;
        for (int p = 0; p < keys; ++p) {
          double s = 0.0;
          for (int d = 0; d < hd; ++d) s += double(q[r * hd + d]) * cache.keys[p * hd + d];
          w[p] = s * scale;
          best = std::max(best, w[p]);
        }
        for (int p = 0; p < keys; ++p) total += (w[p] = std::exp(w[p] - best));
        for (int d = 0; d < hd; ++d) {
          double v = 0.0;
          for (int p = 0; p < keys; ++p) v += w[p] / total * cache.values[p * hd + d];
          ASSERT_NEAR(out[r * hd + d], v, 2e-6) << "hd " << hd << " pos0 " << pos0 << " row " << r;
        }
        // The same row on its own gives the same bits.
        cache.attend(q.data() + r * hd, 1, pos0 + r, scale, row.data());
        ASSERT_TRUE(std::equal(row.begin(), row.end(), out.begin() + r * hd)) << "row " << r;
      }
    }
  }
}

TEST(Kernels, GeluMatchesTheErfFormula) {
  std::vector<float> x(1000 + 7);
  for (size_t i = 0; i < x.size(); ++i) x[i] = -8.0f + 16.0f * i / x.size();
  std::vector<float> y = x;
  kernels::gelu(y.data(), static_cast<long>(y.size()), 2);
  for (size_t i = 0; i < x.size(); ++i)
    ASSERT_NEAR(y[i], 0.5 * x[i] * (1.0 + std::erf(x[i] / std::sqrt(2.0))), 1e-6) << x[i];
}

TEST(Kernels, InstructionSetIsNamed) {
  const std::string name = kernels::instruction_set();
  EXPECT_TRUE(name == "avx512" || name == "avx2" || name == "base") << name;
}

TEST(Kernels, Bf16WeightsGiveTheFp32ResultOfRoundedWeights) {
  EXPECT_EQ(kernels::round_to_bf16(1.0f), 1.0f);
  EXPECT_EQ(kernels::round_to_bf16(1.0f + 1.0f / 256), 1.0f);  // a tie: to even
  EXPECT_EQ(kernels::round_to_bf16(1.0f + 3.0f / 256), 1.0f + 4.0f / 256);
  const int in = 70, out = 45;
  auto W = wave(out * in, 0.37f, 2.0f);
  const auto b = wave(out, 0.9f);
  const kernels::PackedMatrix half(W.data(), out, in, kernels::Precision::kBf16);
  for (float& w : W) w = kernels::round_to_bf16(w);
  const kernels::PackedMatrix rounded(W.data(), out, in);
  EXPECT_LT(half.bytes(), rounded.bytes());
  for (int rows : {1, 4, 20}) {  // 20: panels widened once for many row tiles
    const auto X = wave(rows * in, 0.11f);
    std::vector<float> a(rows * out), c(rows * out);
    kernels::linear(X.data(), rows, half, b.data(), a.data(), false, 2);
    kernels::linear(X.data(), rows, rounded, b.data(), c.data(), false, 2);
    EXPECT_EQ(a, c) << rows << " rows";
  }
}

TEST(Kernels, ExpMatchesStdExp) {
  std::vector<float> x(300 + 5);
  for (size_t i = 0; i < x.size(); ++i) x[i] = -80.0f + 160.0f * i / x.size();
  std::vector<float> y = x;
  kernels::exp_in_place(y.data(), static_cast<long>(y.size()));
  for (size_t i = 0; i < x.size(); ++i)
    ASSERT_NEAR(y[i] / std::exp(double(x[i])), 1.0, 1e-6) << x[i];
}

namespace {

// The mixture's per-bin log-probabilities in plain double, term by term.
double log_sigmoid(double x) { return std::min(x, 0.0) - std::log1p(std::exp(-std::fabs(x))); }

std::vector<double> mixture_reference(const std::vector<kernels::LogisticComponent>& comps,
                                      int bins) {
  std::vector<double> out(bins);
  for (int b = 0; b < bins; ++b) {
    std::vector<double> t;
    for (const auto& c : comps) {
      double lp = c.log_w;
      if (b < bins - 1) lp += log_sigmoid((b + 1.0 - c.mu) * c.inv_s);
      if (b > 0) lp += log_sigmoid(-((b - c.mu) * c.inv_s));
      if (b > 0 && b < bins - 1) lp += c.width;
      t.push_back(lp);
    }
    const double top = *std::max_element(t.begin(), t.end());
    double s = 0.0;
    for (double v : t) s += std::exp(v - top);
    out[b] = top + std::log(s);
  }
  return out;
}

}  // namespace

TEST(Kernels, LogisticMixtureMatchesDoublePrecisionEverywhere) {
  // Narrow and wide scales, locations inside and far outside the bins, unequal weights:
  // the float transcendental terms keep every bin, deep tails included, within 1e-6.
  for (int bins : {1, 2, 17, 256})
    for (double log_s : {-5.0, -1.0, 0.5, 3.0, 6.0})
      for (double mu : {-300.0, 0.2, 40.5, 128.0, 700.0}) {
        std::vector<kernels::LogisticComponent> comps;
        const double w[] = {std::log(0.6), std::log(0.3), std::log(0.1)};
        for (int k = 0; k < 3; ++k) {
          const double s = std::exp(log_s + 0.7 * k), inv = 1.0 / s;
          comps.push_back({w[k], mu + 9.0 * k, inv, std::log(-std::expm1(-inv))});
        }
        for (int K : {1, 3}) {
          std::vector<kernels::LogisticComponent> use(comps.begin(), comps.begin() + K);
          std::vector<double> got(bins);
          kernels::logistic_mixture_log_probs(use.data(), K, bins, got.data());
          const auto want = mixture_reference(use, bins);
          for (int b = 0; b < bins; ++b)
            ASSERT_NEAR(got[b], want[b], 1e-6 + 1e-12 * std::fabs(want[b]))
                << "bins " << bins << " log_s " << log_s << " mu " << mu << " K " << K << " b "
                << b;
        }
      }
}
