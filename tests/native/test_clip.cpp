#include <gtest/gtest.h>

#include <random>

#include "base/error.h"
#include "motion/clip.h"

using namespace dancelm;

namespace {
Clip random_clip(int frames, double fps, unsigned seed, double scale = 0.6) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, scale);
  Clip c = Clip::at_rest(frames, fps);
  for (int t = 0; t < frames; ++t) {
    c.trans[t] = Vec3(0.01 * t, 0.9, -0.02 * t);
    for (int j = 0; j < kSmplJointCount; ++j) c.rotation(t, j) = Vec3(n(rng), n(rng), n(rng));
  }
  return c;
}

Mat3 world_rotation(const Clip& c, int frame, int joint) {
  return forward_kinematics(smpl_skeleton(), c.trans[frame], c.local_matrices(frame))
      .rotations[joint];
}
}  // namespace

TEST(Skeleton, SmplHas24JointsInOrder) {
  const Skeleton& s = smpl_skeleton();
  ASSERT_EQ(s.size(), 24);
  s.validate("smpl");
  EXPECT_EQ(s.names[0], "pelvis");
  EXPECT_EQ(s.names[16], "left_shoulder");
  EXPECT_EQ(s.parents[16], 13);
  EXPECT_GT(s.offsets[1].x(), 0.0);  // the body's left is +X
  EXPECT_THROW(smpl_joint_index("left_toe"), Error);
}

TEST(Skeleton, ForwardKinematicsAtRestGivesRestPositions) {
  const Skeleton& s = smpl_skeleton();
  const auto pose = forward_kinematics(s, Vec3(1, 2, 3), std::vector<Mat3>(24, Mat3::Identity()));
  const auto rest = s.rest_positions();
  for (int j = 0; j < 24; ++j)
    EXPECT_LT((pose.positions[j] - rest[j] - Vec3(1, 2, 3)).norm(), 1e-12);
}

TEST(Skeleton, ForwardKinematicsRotatesChildren) {
  std::vector<Mat3> local(24, Mat3::Identity());
  local[0] = rotation_about_y(3.14159265358979323846);  // turn around: left hip goes to -X
  const auto pose = forward_kinematics(smpl_skeleton(), Vec3::Zero(), local);
  EXPECT_LT(pose.positions[1].x(), 0.0);
}

TEST(Clip, FoldingKeepsTheWorldOrientationOfEveryKeptJoint) {
  const Clip c = random_clip(20, 30, 7);
  const std::vector<std::string> names = {
      "pelvis",         "left_hip",    "right_hip",  "left_knee", "right_knee",
      "left_ankle",     "right_ankle", "spine3",     "neck",      "left_shoulder",
      "right_shoulder", "left_elbow",  "right_elbow"};
  std::vector<int> kept;
  for (const auto& n : names) kept.push_back(smpl_joint_index(n));
  const Clip f = fold_joints(c, kept);
  for (int t = 0; t < c.frames(); ++t) {
    for (int j : kept) {
      EXPECT_LT((world_rotation(f, t, j) - world_rotation(c, t, j)).norm(), 1e-9)
          << smpl_skeleton().names[j] << " frame " << t;
    }
    // dropped joints end at rest
    EXPECT_LT(f.rotation(t, smpl_joint_index("spine1")).norm(), 1e-15);
    EXPECT_LT(f.rotation(t, smpl_joint_index("left_collar")).norm(), 1e-15);
    EXPECT_LT(f.rotation(t, smpl_joint_index("head")).norm(), 1e-15);
  }
  // spine3 really changed: it absorbed spine1 and spine2
  EXPECT_GT((f.rotation(0, 9) - c.rotation(0, 9)).norm(), 1e-3);
  EXPECT_THROW(fold_joints(c, {1, 2}), Error);  // no pelvis
}

TEST(Clip, ResampleKeepsEndpointsAndInterpolates) {
  Clip c = Clip::at_rest(121, 120);
  for (int t = 0; t < 121; ++t) {
    c.trans[t] = Vec3(t / 120.0, 1.0, 0.0);
    c.rotation(t, 18) = Vec3(0.0, 0.0, 1.5 * t / 120.0);  // steady turn of the left elbow
  }
  const Clip r = resample(c, 30);
  ASSERT_EQ(r.frames(), 31);
  EXPECT_DOUBLE_EQ(r.fps, 30);
  for (int k = 0; k < 31; ++k) {
    EXPECT_NEAR(r.trans[k].x(), k / 30.0, 1e-12);
    EXPECT_NEAR(r.rotation(k, 18).z(), 1.5 * k / 30.0, 1e-9);
  }
  // Between two input frames: slerp halfway.
  Clip two = Clip::at_rest(2, 10);
  two.rotation(1, 5) = Vec3(1.0, 0, 0);
  const Clip up = resample(two, 20);
  ASSERT_EQ(up.frames(), 3);
  EXPECT_NEAR(up.rotation(1, 5).x(), 0.5, 1e-12);
}

TEST(Clip, ValidationNamesTheBadValue) {
  Clip c = random_clip(3, 30, 1);
  c.rotation(2, 18) = Vec3(std::nan(""), 0, 0);
  try {
    validate_clip(c, "take.bvh");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("frame 2, joint left_elbow"), std::string::npos)
        << e.what();
  }
  Clip bad_fps = random_clip(3, 30, 1);
  bad_fps.fps = 0;
  EXPECT_THROW(validate_clip(bad_fps, "x"), Error);
}
