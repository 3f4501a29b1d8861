#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "base/error.h"
#include "tokens/quantization_report.h"
#include "tokens/tokenizer.h"

using namespace dancelm;

namespace {
constexpr double kPi = 3.14159265358979323846;

// A dancer who walks a circle, turning through +-pi many times, with swinging limbs.
Clip turning_dance(int frames, double fps) {
  Clip c = Clip::at_rest(frames, fps);
  for (int t = 0; t < frames; ++t) {
    const double s = t / fps;
    const double heading = 2.0 * s;  // a full turn every pi seconds
    c.trans[t] = Vec3(std::sin(heading), 0.9 + 0.02 * std::sin(7 * s), std::cos(heading));
    c.rotation(t, 0) = matrix_to_axis_angle(
        rotation_about_y(heading) * axis_angle_to_matrix(Vec3(0.1 * std::sin(3 * s), 0, 0.05)));
    for (int j = 1; j < kSmplJointCount; ++j)
      c.rotation(t, j) =
          Vec3(0.4 * std::sin(2 * s + j), 0.2 * std::cos(3 * s + j), 0.3 * std::sin(s + 0.5 * j));
  }
  return c;
}

Tokenizer fitted_tokenizer(const Clip& c, int bins = 256) {
  TokenizerSpec base = TokenizerSpec::default_spec();
  base.bins = bins;
  base.conditions["genre"] = {"none", "salsa", "modern"};
  return Tokenizer(Tokenizer::fit(base, {c}, 0.0));
}
}  // namespace

TEST(Tokenizer, DefaultSpecHasThePapersLayout) {
  const Tokenizer t(TokenizerSpec::default_spec());
  EXPECT_EQ(t.channels(), 4 + 13 * 3);
  EXPECT_EQ(t.tokens_per_frame(), 44);
  EXPECT_EQ(t.sep_id(), 256);
  EXPECT_EQ(t.bos_id(), 257);
  EXPECT_EQ(t.vocab_size(), 256 + 2 + 4);
  EXPECT_EQ(t.joint_channels("left_elbow"), (std::vector<int>{37, 38, 39}));
  EXPECT_THROW(t.joint_channels("head"), Error);
}

TEST(Tokenizer, SpecJsonRoundTrip) {
  TokenizerSpec s = fitted_tokenizer(turning_dance(90, 30)).spec();
  const TokenizerSpec back = TokenizerSpec::from_json(s.to_json(), "spec");
  EXPECT_EQ(back.to_json(), s.to_json());
  EXPECT_EQ(back.conditions.at("genre")[1], "salsa");
}

TEST(Tokenizer, BadSpecsNameTheField) {
  const auto expect_error = [](const std::string& json, const std::string& needle) {
    try {
      TokenizerSpec::from_json(json, "spec.json");
      FAIL() << "no error for " << needle;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  std::string good = TokenizerSpec::default_spec().to_json();
  expect_error("{not json", "not valid JSON");
  expect_error("{}", "lacks the field 'format'");
  std::string future = good;
  future.replace(future.find("\"version\": 1"), 12, "\"version\": 99");
  expect_error(future, "version 99");
  std::string bad_joint = good;
  bad_joint.replace(bad_joint.find("\"neck\""), 6, "\"nekc\"");
  expect_error(bad_joint, "unknown SMPL joint 'nekc'");
  std::string bad_bins = good;
  bad_bins.replace(bad_bins.find("\"bins\": 256"), 11, "\"bins\": 9999");
  expect_error(bad_bins, "bins must be");
}

TEST(Tokenizer, EncodeDecodeWithinHalfABin) {
  const Clip c = turning_dance(300, 30);
  const Tokenizer t = fitted_tokenizer(c);
  const std::vector<int> ids = t.encode(c, {{"genre", "salsa"}});
  ASSERT_EQ(ids.size(), static_cast<size_t>(t.prefix_length() + 300 * t.tokens_per_frame()));
  EXPECT_EQ(t.decode_conditions(ids).at("genre"), "salsa");
  const Clip d = t.decode(ids, root_state_at(c, 0));
  ASSERT_EQ(d.frames(), 300);
  const std::vector<double> a = t.channel_values(c), b = t.channel_values(d);
  for (size_t k = 0; k < a.size(); ++k) {
    const int ch = static_cast<int>(k % t.channels());
    const double half = 0.5 * (t.spec().channels[ch].hi - t.spec().channels[ch].lo) / t.bins();
    // Half a bin. The root and pelvis channels are re-read from an integrated decoded
    // path, where the heading's own rounding rotates the next step (a few micro-units).
    const bool integrated = ch < 7;
    EXPECT_LE(std::abs(a[k] - b[k]), integrated ? 1.05 * half + 2e-5 : half + 1e-9)
        << t.spec().channels[ch].name << " value " << k;
  }
}

TEST(Tokenizer, RootChannelsNeverJumpWhenTheDancerTurnsAround) {
  const Clip c = turning_dance(600, 30);
  const Tokenizer t(TokenizerSpec::default_spec());
  const std::vector<double> v = t.channel_values(c);
  for (int f = 1; f < 600; ++f) {
    EXPECT_NEAR(v[f * t.channels() + 0], 2.0 / 30, 1e-6);  // steady heading change
    for (int ch = 4; ch < 7; ++ch)
      EXPECT_LT(std::abs(v[f * t.channels() + ch]), 0.2);  // pelvis tilt small
  }
  // The decoded path integrates back to the circle.
  const Clip d = t.clip_from_channels(v, root_state_at(c, 0));
  for (int f = 0; f < 600; f += 50) EXPECT_LT((d.trans[f] - c.trans[f]).norm(), 1e-6);
}

TEST(Tokenizer, DecodeStartsWhereTheGivenRootStateStands) {
  const Clip c = turning_dance(30, 30);
  const Tokenizer t(TokenizerSpec::default_spec());
  const std::vector<double> v = t.channel_values(c);
  const Clip d = t.clip_from_channels(v, RootState{kPi / 2, 5.0, -3.0});
  EXPECT_NEAR(d.trans[0].x(), 5.0, 1e-12);
  EXPECT_NEAR(d.trans[0].z(), -3.0, 1e-12);
  EXPECT_NEAR(root_state_at(d, 0).heading, kPi / 2, 1e-9);
}

TEST(Tokenizer, TextRoundTripIsExact) {
  const Clip c = turning_dance(40, 30);
  for (int bins : {64, 256, 512}) {
    const Tokenizer t = fitted_tokenizer(c, bins);
    std::vector<int> ids = t.encode(c, {{"genre", "modern"}});
    const std::string text = t.to_text(ids);
    EXPECT_EQ(t.from_text(text), ids);
    EXPECT_EQ(text.rfind("<bos> <dancer:none> <genre:modern> <music:none> <source:none> ", 0), 0u);
    ids.pop_back();  // without the final separator
    EXPECT_EQ(t.from_text(t.to_text(ids)), ids);
    // every bin id shows as one character
    std::vector<int> all;
    for (int b = 0; b < bins; ++b) all.push_back(b);
    EXPECT_EQ(t.from_text(t.to_text(all)), all);
  }
}

TEST(Tokenizer, MalformedInputIsAnErrorThatSaysWhere) {
  const Tokenizer t(TokenizerSpec::default_spec());
  const auto expect_error = [](auto&& f, const std::string& needle) {
    try {
      f();
      FAIL() << "no error for " << needle;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_error([&] { t.from_text("<genre:tango> "); }, "unknown genre 'tango'");
  expect_error([&] { t.from_text("<bos"); }, "never closed");
  expect_error([&] { t.from_text("ab!"); }, "U+0021");
  expect_error([&] { t.from_text("a\xff"); }, "invalid UTF-8");
  expect_error([&] { t.decode({1, 2, 3}); }, "ends inside a frame");
  expect_error([&] { t.decode({t.bos_id(), 0}); }, "ends inside its conditioning prefix");
  expect_error([&] { t.decode({t.bos_id(), 0, 0, 0, 0}); }, "expected a dancer token");
  expect_error([&] { t.to_text({99999}); }, "out of range");
  std::vector<int> frame(t.channels(), 3);
  frame.push_back(7);  // not a separator
  expect_error([&] { t.decode(frame); }, "expected the frame separator");
  Clip nan = Clip::at_rest(2, 30);
  nan.trans[1] = Vec3(0, std::nan(""), 0);
  expect_error([&] { t.encode(nan, {}); }, "frame 1: root translation");
}

TEST(Tokenizer, QuantizationReportStaysWithinHalfABin) {
  const Clip c = turning_dance(200, 30);
  const Tokenizer t = fitted_tokenizer(c);
  const QuantizationReport r = t.quantization_report(c);
  EXPECT_EQ(r.frames, 200);
  ASSERT_EQ(r.per_joint.size(), 13u);
  for (const auto& e : r.per_joint) {
    EXPECT_LE(e.max_abs_in_range_deg, e.half_bin_deg + 1e-9) << e.joint;
    EXPECT_GT(e.mean_abs_deg, 0.0) << e.joint;
  }
  EXPECT_LT(r.mean_abs_error_deg, 0.5);
  EXPECT_EQ(r.root.size(), 4u);
}

TEST(Tokenizer, WithoutRootChannelsThePelvisCarriesItsFullOrientation) {
  TokenizerSpec s = TokenizerSpec::default_spec();
  s.root_channels = false;
  s.channels.clear();
  for (const auto& n : TokenizerSpec::channel_names(s.joints, false))
    s.channels.push_back({n, -kPi, kPi});
  const Tokenizer t(s);
  EXPECT_EQ(t.channels(), 39);
  const Clip c = turning_dance(10, 30);
  const std::vector<double> v = t.channel_values(c);
  EXPECT_NEAR(v[3 * 39 + 0], c.rotation(3, 0).x(), 1e-12);
}
