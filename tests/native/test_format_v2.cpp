// Tokenizer spec version 2 (root height above the floor, contact channels) and the beat
// features of a generation request, natively.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "base/error.h"
#include "generate/beat_inputs.h"
#include "tokens/tokenizer.h"

using namespace dancelm;

namespace {

// Standing, then stepping: the feet come down on a floor at `floor_y` (the pelvis at
// floor_y + 0.93 m), swinging the legs in the middle part.
Clip stepping_clip(double floor_y, int frames = 90) {
  Clip clip = Clip::at_rest(frames, 30.0);
  const int lhip = smpl_joint_index("left_hip"), rhip = smpl_joint_index("right_hip");
  for (int t = 0; t < frames; ++t) {
    const double swing = (t > 30 && t < 60) ? 0.5 * std::sin(0.4 * (t - 30)) : 0.0;
    clip.rotation(t, lhip) = Vec3(swing, 0, 0);
    clip.rotation(t, rhip) = Vec3(-swing, 0, 0);
    // The pelvis bobs by up to 3 cm, so the fitted height range is not degenerate.
    clip.trans[t] = Vec3(0.0, floor_y + 0.93 - 0.03 * std::abs(swing), 0.01 * t);
  }
  return clip;
}

TokenizerSpec v2_spec() {
  TokenizerSpec spec = TokenizerSpec::default_spec(kRootHeightFloor, true);
  return Tokenizer::fit(spec, {stepping_clip(0.0)}, 0.0);
}

}  // namespace

TEST(TokenizerSpecV2, WritesVersion1WithoutTheNewFieldsAndReadsBoth) {
  const TokenizerSpec v1 = TokenizerSpec::default_spec();
  EXPECT_EQ(v1.version(), 1);
  EXPECT_EQ(v1.to_json().find("root_height"), std::string::npos);
  const TokenizerSpec v2 = v2_spec();
  EXPECT_EQ(v2.version(), 2);
  const TokenizerSpec back = TokenizerSpec::from_json(v2.to_json(), "spec");
  EXPECT_EQ(back.root_height, kRootHeightFloor);
  EXPECT_TRUE(back.contact_channels);
  EXPECT_EQ(back.channels.front().name, "contact.left_foot");
  EXPECT_EQ(back.root_channel_offset(), 2);
  EXPECT_EQ(back.joint_channel_offset(), 6);
}

TEST(TokenizerSpecV2, ContactBinsAreTheEdgesAndTheGrammarAllowsNoOther) {
  const Tokenizer tok(v2_spec());
  const Clip clip = stepping_clip(0.0);
  const std::vector<int> bins = tok.encode_frames(clip);
  const int C = tok.channels(), B = tok.bins();
  int on = 0;
  for (size_t k = 0; k < bins.size(); k += C)
    for (int c = 0; c < 2; ++c) {
      EXPECT_TRUE(bins[k + c] == 0 || bins[k + c] == B - 1);
      on += bins[k + c] == B - 1;
    }
  EXPECT_GT(on, 0);
  EXPECT_TRUE(tok.allowed_bin(0, 0) && tok.allowed_bin(1, B - 1));
  EXPECT_FALSE(tok.allowed_bin(0, 1));
  EXPECT_TRUE(tok.allowed_bin(2, 1));  // a root channel takes every bin
  std::vector<int> ids = tok.encode(clip, {});
  ids[tok.prefix_length() + 1] = 3;
  try {
    tok.decode(ids);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("contact.right_foot"), std::string::npos) << e.what();
  }
}

TEST(TokenizerSpecV2, HeightIsAboveTheFloorAndDecodesOntoTheGivenOne) {
  const Tokenizer tok(v2_spec());
  const Clip low = stepping_clip(0.0), high = stepping_clip(1.5);
  // The same bins but where a height lies on a bin edge, which rounding may move by one.
  const std::vector<int> a = tok.encode_frames(low), b = tok.encode_frames(high);
  const int C = tok.channels(), height = tok.spec().root_channel_offset() + 3;
  ASSERT_EQ(a.size(), b.size());
  for (size_t k = 0; k < a.size(); ++k) {
    if (static_cast<int>(k % C) == height)
      EXPECT_LE(std::abs(a[k] - b[k]), 1) << k;
    else
      EXPECT_EQ(a[k], b[k]) << k;
  }
  EXPECT_NEAR(tok.floor_height(high) - tok.floor_height(low), 1.5, 1e-9);
  const std::vector<int> ids = tok.encode(high, {});
  const Clip back = tok.decode(ids, tok.start_state(high, 0));
  const Clip zero = tok.decode(ids);
  for (int t = 0; t < back.frames(); ++t) {
    EXPECT_NEAR(back.trans[t].y(), high.trans[t].y(), 0.01);
    EXPECT_NEAR(back.trans[t].y() - zero.trans[t].y(), tok.floor_height(high), 1e-9);
  }
}

TEST(BeatInputs, PhaseFromATempoGridAndFromBeatTimes) {
  BeatRequest grid;
  grid.bpm = 120.0;  // a beat every 15 frames at 30 fps
  grid.first_beat = 3.0;
  const BeatFeatures on = beat_features(grid, 30.0, 18);
  EXPECT_FLOAT_EQ(on[0], 1.0f);
  EXPECT_NEAR(on[1], 0.0, 1e-6);  // sin 0
  EXPECT_NEAR(on[2], 1.0, 1e-6);  // cos 0
  EXPECT_NEAR(on[3], (120.0 - 107.5) / 27.5, 1e-6);
  const BeatFeatures half = beat_features(grid, 30.0, 10);  // 7/15 of a beat
  EXPECT_NEAR(half[1], std::sin(2 * M_PI * 7.0 / 15.0), 1e-6);
  EXPECT_NEAR(beat_features(grid, 30.0, 0)[2], std::cos(2 * M_PI * -3.0 / 15.0), 1e-6);

  BeatRequest times;
  times.beat_frames = {10.0, 20.0, 40.0};
  EXPECT_NEAR(beat_features(times, 30.0, 15)[2], -1.0, 1e-6);  // half way: cos pi
  EXPECT_NEAR(beat_features(times, 30.0, 15)[3], (180.0 - 107.5) / 27.5, 1e-5);
  EXPECT_NEAR(beat_features(times, 30.0, 30)[2], -1.0, 1e-6);  // the longer interval
  EXPECT_NEAR(beat_features(times, 30.0, 50)[2], -1.0, 1e-6);  // the last one extended
  EXPECT_NEAR(beat_features(times, 30.0, 5)[2], -1.0, 1e-6);   // the first one extended

  const BeatFeatures none = beat_features(BeatRequest(), 30.0, 7);
  for (float x : none) EXPECT_EQ(x, 0.0f);
}

TEST(BeatInputs, BadRequestsNameTheField) {
  BeatRequest r;
  r.bpm = -1;
  EXPECT_THROW(r.validate(), Error);
  r = BeatRequest();
  r.beat_frames = {4.0, 4.0};
  try {
    r.validate();
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("beat_frames"), std::string::npos);
  }
  r.beat_frames = {4.0};
  EXPECT_THROW(r.validate(), Error);
  r.beat_frames = {1.0, 2.0};
  r.bpm = 100;
  EXPECT_THROW(r.validate(), Error);
}
