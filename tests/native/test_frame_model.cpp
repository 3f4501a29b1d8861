// The frame model's native pieces that have no PyTorch counterpart to compare with
// directly: the discretised logistic mixture (a distribution over the bins, whatever the
// location and scale) and the architecture header's checks.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "base/error.h"
#include "model/frame_config.h"
#include "model/mixture.h"

namespace dancelm {
namespace {

double sigmoid(double x) { return 1.0 / (1.0 + std::exp(-x)); }

TEST(Mixture, EveryDistributionSumsToOne) {
  const int B = 256;
  std::vector<double> lp(B);
  for (int K : {1, 2, 4}) {
    for (double mu : {-40.0, 0.3, 17.5, 128.0, 255.9, 300.0}) {
      for (double log_scale : {-4.0, 0.0, 1.5, 5.5}) {
        std::vector<float> raw(3 * K);
        for (int k = 0; k < K; ++k) {
          raw[k] = 0.3f * k;             // weight logits
          raw[K + k] = 0.7f * k - 1.0f;  // location offsets (base scales)
          raw[2 * K + k] = -0.4f * k;    // log-scale offsets
        }
        bin_log_probs({K, B}, raw.data(), nullptr, mu, log_scale, lp.data());
        double total = 0.0;
        for (double v : lp) {
          ASSERT_TRUE(std::isfinite(v));
          total += std::exp(v);
        }
        // 1e-6: bin_log_probs takes the bounded transcendental terms in float (absolute
        // error below 2e-7 a bin, kernels_mixture.cpp); bin_log_prob stays in double.
        EXPECT_NEAR(total, 1.0, 1e-6) << K << " " << mu << " " << log_scale;
        for (int target : {0, 1, 100, 254, 255})
          EXPECT_NEAR(bin_log_prob({K, B}, raw.data(), mu, log_scale, target), lp[target], 1e-6);
      }
    }
  }
}

TEST(Mixture, OneComponentIsTheDifferenceOfTwoSigmoids) {
  const int B = 64;
  const float raw[3] = {0.0f, 0.0f, 0.0f};
  std::vector<double> lp(B);
  const double mu = 20.25, s = 2.5;
  bin_log_probs({1, B}, raw, nullptr, mu, std::log(s), lp.data());
  // To 5e-7 (bin_log_probs' float transcendental terms: below 2e-7 of log-probability).
  for (int b = 1; b < B - 1; ++b)
    EXPECT_NEAR(std::exp(lp[b]), sigmoid((b + 1 - mu) / s) - sigmoid((b - mu) / s), 5e-7);
  EXPECT_NEAR(std::exp(lp[0]), sigmoid((1 - mu) / s), 5e-7);                // the lower tail
  EXPECT_NEAR(std::exp(lp[B - 1]), 1.0 - sigmoid((B - 1 - mu) / s), 5e-7);  // the upper tail
}

TEST(Mixture, FreeLogitsAreRenormalised) {
  const int B = 8;
  std::vector<float> logits = {0, 1, 2, 3, 4, 5, 6, 7};
  std::vector<double> lp(B);
  bin_log_probs({0, B}, nullptr, logits.data(), 0.0, 0.0, lp.data());
  double total = 0.0;
  for (int b = 0; b < B; ++b) total += std::exp(lp[b]);
  EXPECT_NEAR(total, 1.0, 1e-12);
  EXPECT_NEAR(lp[7] - lp[0], 7.0, 1e-12);  // a softmax of the logits
}

const char* kGood =
    R"({"architecture":"frame","vocab_size":272,"channels":43,"bins":256,"prefix":5,)"
    R"("block_frames":32,"n_layer":2,"n_head":4,"n_embd":64,"bin_embd":4,"dec_layer":1,)"
    R"("dec_head":2,"dec_embd":32,"mixtures":2,"softmax":false,"linear_frames":4})";

TEST(FrameConfig, RoundTripsAndCountsItsTensors) {
  const FrameConfig c = FrameConfig::from_json(kGood, "test");
  EXPECT_EQ(FrameConfig::from_json(c.to_json(), "again").to_json(), c.to_json());
  int64_t total = 0;
  for (const auto& t : expected_tensors(c)) {
    int64_t n = 1;
    for (auto d : t.shape) n *= d;
    total += n;
  }
  EXPECT_EQ(total, parameter_count(c));
  EXPECT_EQ(c.temporal_positions(), 37);
}

std::string with(const std::string& field, const std::string& value) {
  std::string s = kGood;
  const auto at = s.find("\"" + field + "\":");
  const auto start = at + field.size() + 3;
  const auto end = s.find_first_of(",}", start);
  return s.substr(0, start) + value + s.substr(end);
}

TEST(FrameConfig, ErrorsNameTheField) {
  auto message = [](const std::string& json) {
    try {
      FrameConfig::from_json(json, "file.safetensors");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(with("dec_embd", "33")).find("dec_embd"), std::string::npos);
  EXPECT_NE(message(with("mixtures", "\"four\"")).find("'mixtures'"), std::string::npos);
  EXPECT_NE(message(with("softmax", "1")).find("'softmax'"), std::string::npos);
  EXPECT_NE(message(with("n_layer", "0")).find("'n_layer'"), std::string::npos);
  EXPECT_NE(message(with("mixtures", "65")).find("at most 64"), std::string::npos);
  EXPECT_NE(message(with("architecture", "\"gpt\"")).find("architecture"), std::string::npos);
  // Sizes that would need far more memory than any model: refused before allocating.
  std::string huge = with("n_embd", "1048576");
  huge.replace(huge.find("\"n_layer\":2"), 11, "\"n_layer\":1048576");
  EXPECT_NE(message(huge).find("parameters"), std::string::npos);
  EXPECT_NE(message("[1, 2]").find("not a JSON object"), std::string::npos);
  EXPECT_NE(message(kGood).find("no error"), std::string::npos);
}

}  // namespace
}  // namespace dancelm
