// Unit tests of the sampler chain, the context window rule and the safetensors reader.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <string>

#include "base/error.h"
#include "generate/context_window.h"
#include "generate/sampler.h"
#include "kernels/kernels.h"
#include "model/safetensors.h"

using namespace dancelm;

namespace {

std::vector<Candidate> candidates(std::vector<float> logits) {
  return grammar_candidates(logits.data(), 0, static_cast<int>(logits.size()));
}

std::string write_file(const std::string& name, const std::string& bytes) {
  const std::string path = ::testing::TempDir() + name;
  std::ofstream(path, std::ios::binary) << bytes;
  return path;
}

std::string safetensors_bytes(const std::string& header, const std::string& data) {
  std::string out(8, '\0');
  uint64_t n = header.size();
  for (int i = 0; i < 8; ++i) out[i] = static_cast<char>((n >> (8 * i)) & 0xff);
  return out + header + data;
}

}  // namespace

TEST(Sampler, GrammarMaskKeepsOnlyTheAllowedRange) {
  std::vector<float> logits = {5, 1, 2, 3, 9};
  auto c = grammar_candidates(logits.data(), 1, 4);
  ASSERT_EQ(c.size(), 3u);
  EXPECT_EQ(c.front().id, 1);
  EXPECT_EQ(c.back().id, 3);
  EXPECT_THROW(grammar_candidates(logits.data(), 2, 2), Error);
}

TEST(Sampler, TemperatureZeroIsGreedyAndOtherwiseScales) {
  auto c = candidates({1, 4, 4, 2});
  apply_temperature(c, 0.0);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c[0].id, 1);  // ties go to the lower id
  auto d = candidates({1, 2});
  apply_temperature(d, 0.5);
  EXPECT_FLOAT_EQ(d[1].logit, 4.0f);
}

TEST(Sampler, TopKKeepsTheBest) {
  auto c = candidates({0.1f, 3, 2, 5, 1});
  apply_top_k(c, 2);
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c[0].id, 3);
  EXPECT_EQ(c[1].id, 1);
  auto all = candidates({1, 2});
  apply_top_k(all, 0);
  EXPECT_EQ(all.size(), 2u);
}

TEST(Sampler, TopPKeepsTheSmallestSetReachingP) {
  // probabilities 0.5, 0.25, 0.125, 0.125
  const float l2 = std::log(2.0f);
  auto c = candidates({3 * l2, 2 * l2, l2, l2});
  apply_top_p(c, 0.7);
  ASSERT_EQ(c.size(), 2u);
  auto d = candidates({3 * l2, 2 * l2, l2, l2});
  apply_top_p(d, 0.4);
  EXPECT_EQ(d.size(), 1u);
}

TEST(Sampler, DrawFollowsTheSoftmax) {
  Rng rng(42);
  auto c = candidates({0, std::log(3.0f)});  // 1 : 3
  int ones = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) ones += draw(c, rng) == 1;
  EXPECT_NEAR(ones / static_cast<double>(n), 0.75, 0.015);
}

TEST(Sampler, GeneratorsAreDeterministicAndDistinctPerVariation) {
  Rng a(variation_seed(7, 0)), b(variation_seed(7, 0)), c(variation_seed(7, 1));
  for (int i = 0; i < 100; ++i) {
    const uint64_t x = a.next();
    EXPECT_EQ(x, b.next());
    EXPECT_NE(x, c.next());
  }
  Rng u(1);
  for (int i = 0; i < 1000; ++i) {
    const double v = u.uniform();
    EXPECT_GE(v, 0.0);
    EXPECT_LT(v, 1.0);
  }
}

TEST(Sampler, ParametersAreValidated) {
  SamplingParams p;
  p.validate();
  p.top_p = 1.5;
  EXPECT_THROW(p.validate(), Error);
  p = {};
  p.temperature = -0.1;
  EXPECT_THROW(p.validate(), Error);
}

TEST(ContextWindow, KeepsPrefixAndNewestWholeFrames) {
  // 5 prefix tokens, 10 tokens a frame, window 50: frames of 10 need 9 inputs of their own.
  ContextWindow w(50, 5, 10);
  EXPECT_EQ(w.max_whole_frames(), 3);  // 5 + 3*10 + 9 = 44 <= 50; 4 frames would be 54
  EXPECT_EQ(w.keep_frames(), 2);
  for (int k = 0; k <= 3; ++k) EXPECT_TRUE(w.frame_fits(k)) << k;
  EXPECT_FALSE(w.frame_fits(4));
  EXPECT_TRUE(w.slide_for_frame(4));
  EXPECT_EQ(w.first_frame(), 2);
  EXPECT_EQ(w.first_token(), 25);
  EXPECT_FALSE(w.slide_for_frame(5));
  EXPECT_THROW(ContextWindow(20, 5, 10), Error);
  ContextWindow keep1(50, 5, 10, 1);
  keep1.slide_for_frame(4);
  EXPECT_EQ(keep1.first_frame(), 3);
}

TEST(ContextWindow, SpansAreTheWindowSlidFrameByFrame) {
  // The example above: 3 whole frames fit, 2 are kept.
  const auto spans = window_spans(ContextWindow(50, 5, 10), 8);
  ASSERT_EQ(spans.size(), 3u);
  EXPECT_EQ(spans[0].first_frame, 0);
  EXPECT_EQ(spans[0].last_frame, 3);
  EXPECT_EQ(spans[1].first_frame, 2);
  EXPECT_EQ(spans[1].first_predicted, 4);
  EXPECT_EQ(spans[1].last_frame, 5);
  EXPECT_EQ(spans[2].first_frame, 4);
  EXPECT_EQ(spans[2].first_predicted, 6);
  EXPECT_EQ(spans[2].last_frame, 7);
  EXPECT_TRUE(window_spans(ContextWindow(50, 5, 10), 0).empty());
  // Over many windows: every frame predicted once, in order, by the window that
  // slide_for_frame gives it, and that window holds it.
  for (int block = 4; block < 60; block += 3)
    for (int prefix = 1; prefix < 6; ++prefix)
      for (int tpf = 1; tpf < 5; ++tpf)
        for (int keep = 0; keep < 4; ++keep) {
          if ((block - prefix - (tpf - 1)) / tpf < 1) continue;
          ContextWindow sliding(block, prefix, tpf, keep);
          int k = 0;
          for (const WindowSpan& s : window_spans(ContextWindow(block, prefix, tpf, keep), 40)) {
            EXPECT_EQ(s.first_predicted, k);
            for (; k <= s.last_frame; ++k) {
              sliding.slide_for_frame(k);
              EXPECT_EQ(sliding.first_frame(), s.first_frame) << block << " " << k;
              EXPECT_TRUE(sliding.frame_fits(k));
            }
          }
          EXPECT_EQ(k, 40);
        }
}

TEST(Kernels, LinearMatchesANaiveProduct) {
  const int rows = 5, in = 37, out = 19;
  std::vector<float> X(rows * in), W(out * in), b(out), Y(rows * out, 1.0f);
  for (size_t i = 0; i < X.size(); ++i) X[i] = std::sin(0.3f * i);
  for (size_t i = 0; i < W.size(); ++i) W[i] = std::cos(0.7f * i);
  for (int o = 0; o < out; ++o) b[o] = 0.1f * o;
  kernels::linear(X.data(), rows, in, W.data(), b.data(), out, Y.data(), true, 2);
  for (int r = 0; r < rows; ++r)
    for (int o = 0; o < out; ++o) {
      double s = 1.0 + b[o];
      for (int k = 0; k < in; ++k) s += double(X[r * in + k]) * W[o * in + k];
      EXPECT_NEAR(Y[r * out + o], s, 1e-4);
    }
}

TEST(Safetensors, ReadsAValidFile) {
  const std::string path = write_file(
      "ok.safetensors",
      safetensors_bytes(
          R"({"__metadata__":{"a":"b"},"t":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}})",
          std::string("\0\0\x80\x3f\0\0\0\x40", 8)));
  const auto f = read_safetensors_header(path);
  ASSERT_EQ(f.tensors.size(), 1u);
  EXPECT_EQ(f.metadata.at("a"), "b");
  const auto v = read_tensor_as_float(f, f.tensors[0]);
  EXPECT_EQ(v, (std::vector<float>{1.0f, 2.0f}));
}

TEST(Safetensors, StructuralErrorsNameFileAndProblem) {
  const std::map<std::string, std::string> cases = {
      {"short", "abc"},
      {"length", safetensors_bytes("{}", "") + std::string(1, '\0') + "xx"},
      {"json", safetensors_bytes("{not json}", "")},
      {"dtype",
       safetensors_bytes(R"({"t":{"dtype":"Q7","shape":[1],"data_offsets":[0,4]}})", "abcd")},
      {"size",
       safetensors_bytes(R"({"t":{"dtype":"F32","shape":[2],"data_offsets":[0,4]}})", "abcd")},
      {"beyond",
       safetensors_bytes(R"({"t":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}})", "abcd")},
      {"overlap", safetensors_bytes(R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[0,4]},)"
                                    R"("b":{"dtype":"F32","shape":[1],"data_offsets":[2,6]}})",
                                    "abcdef")},
  };
  for (const auto& [name, bytes] : cases) {
    std::string content = bytes;
    if (name == "length") content[0] = 100;  // header length beyond the file
    const std::string path = write_file(name + ".safetensors", content);
    try {
      read_safetensors_header(path);
      ADD_FAILURE() << name << ": no error";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    }
  }
}

TEST(Sampler, NanLogitsAndTinyTemperaturesKeepTheOrder) {
  // A NaN logit (a broken network's) is never drawn and never reaches the sorts of top-k
  // and top-p; a temperature whose inverse is no float is greedy.
  const float nan = std::nanf("");
  const std::vector<float> logits = {nan, -1.0f, nan, -0.5f, -3.0f, nan};
  SamplingParams p;
  p.top_k = 2;
  p.top_p = 0.9;
  for (uint64_t seed = 0; seed < 50; ++seed) {
    Rng rng(seed);
    const int id = sample_token(logits.data(), 0, 6, p, rng);
    EXPECT_TRUE(id == 1 || id == 3) << id;
  }
  p = SamplingParams();
  p.temperature = 1e-300;
  Rng rng(1);
  EXPECT_EQ(sample_token(logits.data(), 0, 6, p, rng), 3);
}

TEST(Sampler, ChannelCandidatesKeepOnlyFiniteBinsAndGuideOnlyFiniteOnes) {
  const double inf = HUGE_VAL, nan = std::nan("");
  const std::vector<double> none = {nan, -inf, nan};
  EXPECT_TRUE(channel_candidates(none.data(), nullptr, 3, 1.0).empty());
  EXPECT_TRUE(channel_candidates(none.data(), none.data(), 3, 2.0).empty());
  // The unconditional model says bin 0 is impossible: the mix would be +inf there (and NaN
  // with a -inf conditioned value); bin 0 goes unguided and the result is a distribution.
  const std::vector<double> lc = {std::log(0.5), std::log(0.25), std::log(0.25)};
  const std::vector<double> lu = {-inf, std::log(0.5), nan};
  const std::vector<Candidate> c = channel_candidates(lc.data(), lu.data(), 3, 3.0);
  ASSERT_EQ(c.size(), 3u);
  double total = 0.0;
  for (const Candidate& x : c) {
    EXPECT_TRUE(std::isfinite(x.logit)) << x.id;
    total += std::exp(x.logit);
  }
  EXPECT_NEAR(total, 1.0, 1e-6);
}
