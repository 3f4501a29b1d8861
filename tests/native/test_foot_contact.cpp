// The one floor rule and the foot contact labels (floor.h, foot_contact.h) on self-made
// clips whose floor and contacts are known by construction.
#include <gtest/gtest.h>

#include <cmath>

#include "error_of.h"
#include "motion/clip.h"
#include "motion/floor.h"
#include "motion/foot_contact.h"

namespace dancelm {
namespace {

constexpr double kFps = 30.0;

// The height of the rest pose's lower toe below its pelvis (SMPL's right toe sits 0.4 mm
// lower than its left).
double toe_depth() {
  const std::vector<Vec3> p = clip_joint_positions(Clip::at_rest(1, kFps), 0);
  return -std::min(p[foot_joints()[0].toe].y(), p[foot_joints()[1].toe].y());
}

// Standing still at rest with the toes at `floor`.
Clip standing(int frames, double floor) {
  Clip c = Clip::at_rest(frames, kFps);
  for (int t = 0; t < frames; ++t) c.trans[t] = Vec3(0.0, floor + toe_depth(), 0.0);
  return c;
}

TEST(Floor, RestPoseStandsOnItsToes) {
  const Clip c = standing(40, 0.37);
  // The rest pose's ankle is its rest height above the toe: both give the same low point.
  const std::vector<Vec3> p = clip_joint_positions(c, 0);
  EXPECT_NEAR(foot_low_point(p, 1), 0.37, 1e-12);
  EXPECT_NEAR(p[foot_joints()[1].ankle].y() - ankle_rest_height(1), 0.37, 1e-12);
  EXPECT_NEAR(clip_floor(c), 0.37, 1e-12);
}

TEST(Floor, OneGlitchDoesNotMoveIt) {
  Clip c = standing(60, 0.0);
  c.trans[30].y() -= 0.5;  // one frame through the floor: a bare minimum would follow it
  c.trans[31].y() -= 0.3;
  EXPECT_NEAR(clip_floor(c), 0.0, 1e-12);
}

TEST(Floor, ALiftedStillFootDoesNotCount) {
  // The body stands on its right foot; the left is held still 0.3 m up: the lower foot is
  // the one that supports.
  Clip c = standing(40, 0.1);
  for (int t = 0; t < c.frames(); ++t)
    c.rotation(t, smpl_joint_index("left_hip")) = Vec3(-1.2, 0.0, 0.0);
  EXPECT_NEAR(clip_floor(c), 0.1, 1e-12);
}

TEST(Floor, AJumpWithNoSupportGetsItsLowestPoint) {
  // Every frame in the air and moving fast: no support frame. The floor is the lowest the
  // feet reach (never above a foot), not the mean or the first frame.
  Clip c = standing(20, 0.0);
  for (int t = 0; t < 20; ++t) {
    const double s = t / kFps;
    c.trans[t] += Vec3(1.5 * s, 0.2 + 2.0 * s - 4.9 * s * s, 0.0);
  }
  const FootTrack track = foot_track(c);
  double lowest = INFINITY;
  for (int t = 0; t < track.frames; ++t)
    for (int f = 0; f < kFeet; ++f) {
      lowest = std::min(lowest, track.low_at(t, f));
      EXPECT_GT(track.speed_at(t, f), FloorRule().still_speed);
    }
  EXPECT_EQ(clip_floor(c), lowest);
}

TEST(Floor, BadSeriesAreRefusedByName) {
  EXPECT_NE(error_of([] { floor_of_series({}, {}, kFps); }).find("no frames"), std::string::npos);
  EXPECT_NE(error_of([] { floor_of_series({0.0, 0.1}, {0.0}, kFps); }).find("1 speeds for 2"),
            std::string::npos);
  EXPECT_NE(error_of([] { floor_of_series({0.0, NAN}, {0.0, 0.0}, kFps); }).find("frame 1"),
            std::string::npos);
}

// Standing on both feet; the left foot lifts (hip flexed, knee bent) over frames [a, b).
Clip step(int frames, int a, int b, double lift_rad) {
  Clip c = standing(frames, 0.0);
  for (int t = a; t < b; ++t) {
    const double u = std::sin(M_PI * (t - a + 1) / (b - a + 1));
    c.rotation(t, smpl_joint_index("left_hip")) = Vec3(-lift_rad * u, 0.0, 0.0);
    c.rotation(t, smpl_joint_index("left_knee")) = Vec3(2.0 * lift_rad * u, 0.0, 0.0);
  }
  return c;
}

TEST(FootContact, AStepLiftsOneFoot) {
  const Clip c = step(60, 20, 40, 1.0);
  const std::vector<uint8_t> labels = foot_contact(c);
  ASSERT_EQ(labels.size(), 120u);
  for (int t = 0; t < 60; ++t) EXPECT_EQ(labels[2 * t + 1], 1) << "right, frame " << t;
  for (int t = 0; t < 19; ++t) EXPECT_EQ(labels[2 * t], 1) << "left, frame " << t;
  for (int t = 24; t < 37; ++t) EXPECT_EQ(labels[2 * t], 0) << "left, frame " << t;
  for (int t = 42; t < 60; ++t) EXPECT_EQ(labels[2 * t], 1) << "left, frame " << t;
}

// A hand-made track: one foot's heights and speeds (the other far up in the air).
FootTrack track_of(const std::vector<double>& height, const std::vector<double>& speed) {
  FootTrack t;
  t.fps = kFps;
  t.frames = static_cast<int>(height.size());
  for (int k = 0; k < t.frames; ++k) {
    t.low.insert(t.low.end(), {height[k], 1.0});
    t.speed.insert(t.speed.end(), {speed[k], 2.0});
  }
  return t;
}

TEST(FootContact, HysteresisHoldsAHoveringFootAndNeedsALowOneToLand) {
  const ContactRule rule;
  const double between = 0.5 * (rule.enter_height + rule.exit_height);
  // In contact, then hovering between the two heights: stays planted.
  std::vector<double> h = {0.0, 0.0, between, 0.0, between, between, 0.0, 0.0};
  std::vector<double> s(h.size(), 0.0);
  std::vector<uint8_t> l = foot_contact(track_of(h, s), 0.0);
  for (size_t t = 0; t < h.size(); ++t) EXPECT_EQ(l[2 * t], 1) << t;
  // Coming down from the air to that height: not yet landed.
  h = {0.5, 0.3, between, between, between, 0.0, 0.0, 0.0};
  l = foot_contact(track_of(h, s), 0.0);
  const std::vector<uint8_t> want = {0, 0, 0, 0, 0, 1, 1, 1};
  for (size_t t = 0; t < h.size(); ++t) EXPECT_EQ(l[2 * t], want[t]) << t;
  // Speed has its hysteresis too: sliding faster than the exit speed lifts it.
  h.assign(6, 0.0);
  s = {0.0, 0.0, 0.5 * (rule.enter_speed + rule.exit_speed), rule.exit_speed + 0.1, 0.0, 0.0};
  l = foot_contact(track_of(h, s), 0.0);
  const std::vector<uint8_t> want2 = {1, 1, 1, 0, 1, 1};
  for (size_t t = 0; t < h.size(); ++t) EXPECT_EQ(l[2 * t], want2[t]) << t;
}

TEST(FootContact, OneFrameTouchIsFlicker) {
  const std::vector<double> h = {0.3, 0.3, 0.0, 0.3, 0.3, 0.0, 0.0, 0.3};
  const std::vector<uint8_t> l = foot_contact(track_of(h, std::vector<double>(8, 0.0)), 0.0);
  const std::vector<uint8_t> want = {0, 0, 0, 0, 0, 1, 1, 0};
  for (size_t t = 0; t < h.size(); ++t) EXPECT_EQ(l[2 * t], want[t]) << t;
  for (size_t t = 0; t < h.size(); ++t) EXPECT_EQ(l[2 * t + 1], 0) << t;
}

TEST(FootContact, TheFloorIsWhereHeightsCountFrom) {
  const Clip c = standing(20, 1.0);  // AIST++ stands its dancers about 1 m up
  for (uint8_t v : foot_contact(foot_track(c), 1.0)) EXPECT_EQ(v, 1);
  for (uint8_t v : foot_contact(foot_track(c), 0.0)) EXPECT_EQ(v, 0);
  for (uint8_t v : foot_contact(c)) EXPECT_EQ(v, 1);  // the clip's own floor
  EXPECT_NE(error_of([&] { foot_contact(foot_track(c), NAN); }).find("floor"), std::string::npos);
}

}  // namespace
}  // namespace dancelm
