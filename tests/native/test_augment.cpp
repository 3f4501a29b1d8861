// Data augmentation on Clips: left-right mirroring (mirror.h) and subsampling phases
// (resample with a start time, clip.h).
#include <gtest/gtest.h>

#include <random>

#include "base/error.h"
#include "motion/clip.h"
#include "motion/mirror.h"

namespace dancelm {
namespace {

const Mat3 kMirror = Vec3(-1.0, 1.0, 1.0).asDiagonal();

Clip random_clip(int frames, double fps, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 0.8);
  Clip c = Clip::at_rest(frames, fps);
  for (int t = 0; t < frames; ++t) {
    c.trans[t] = Vec3(n(rng), 0.9 + 0.1 * n(rng), n(rng));
    for (int j = 0; j < kSmplJointCount; ++j) c.rotation(t, j) = Vec3(n(rng), n(rng), n(rng));
  }
  return c;
}

// SMPL's skeleton with its offsets made left-right symmetric: each joint's offset is the
// mean of its own and its partner's reflected offset.
Skeleton symmetric_smpl() {
  Skeleton s = smpl_skeleton();
  const auto& partner = smpl_mirror_joints();
  for (int j = 0; j < s.size(); ++j)
    s.offsets[j] =
        0.5 * (smpl_skeleton().offsets[j] + kMirror * smpl_skeleton().offsets[partner[j]]);
  return s;
}

TEST(Mirror, PartnersSwapLeftAndRightAndKeepTheMiddle) {
  const auto& partner = smpl_mirror_joints();
  ASSERT_EQ(static_cast<int>(partner.size()), kSmplJointCount);
  EXPECT_EQ(partner[smpl_joint_index("left_hip")], smpl_joint_index("right_hip"));
  EXPECT_EQ(partner[smpl_joint_index("right_hand")], smpl_joint_index("left_hand"));
  EXPECT_EQ(partner[smpl_joint_index("left_collar")], smpl_joint_index("right_collar"));
  for (const char* middle : {"pelvis", "spine1", "spine2", "spine3", "neck", "head"})
    EXPECT_EQ(partner[smpl_joint_index(middle)], smpl_joint_index(middle)) << middle;
  for (int j = 0; j < kSmplJointCount; ++j) EXPECT_EQ(partner[partner[j]], j);
}

TEST(Mirror, MirroringTwiceIsTheIdentity) {
  const Clip c = random_clip(50, 30.0, 3);
  const Clip once = mirror_clip(c);
  const Clip twice = mirror_clip(once);
  ASSERT_EQ(twice.frames(), c.frames());
  EXPECT_EQ(twice.fps, c.fps);
  EXPECT_EQ(twice.trans, c.trans);  // exactly: only signs and places change
  EXPECT_EQ(twice.rotations, c.rotations);
  EXPECT_NE(once.rotations, c.rotations);
}

TEST(Mirror, ForwardKinematicsOfTheMirrorIsTheReflectedForwardKinematics) {
  const Clip c = random_clip(60, 30.0, 11);
  const Clip m = mirror_clip(c);
  const auto& partner = smpl_mirror_joints();
  const Skeleton symmetric = symmetric_smpl();
  double worst_rotation = 0.0, worst_position = 0.0, smpl_position = 0.0;
  for (int t = 0; t < c.frames(); ++t) {
    // World rotations: exact for any skeleton (offsets do not enter them).
    const WorldPose a = forward_kinematics(smpl_skeleton(), c.trans[t], c.local_matrices(t));
    const WorldPose b = forward_kinematics(smpl_skeleton(), m.trans[t], m.local_matrices(t));
    // Positions: exact on a symmetric rest skeleton.
    const WorldPose as = forward_kinematics(symmetric, c.trans[t], c.local_matrices(t));
    const WorldPose bs = forward_kinematics(symmetric, m.trans[t], m.local_matrices(t));
    for (int j = 0; j < kSmplJointCount; ++j) {
      const int k = partner[j];
      worst_rotation =
          std::max(worst_rotation,
                   (b.rotations[k] - kMirror * a.rotations[j] * kMirror).cwiseAbs().maxCoeff());
      worst_position =
          std::max(worst_position, (bs.positions[k] - kMirror * as.positions[j]).norm());
      smpl_position = std::max(smpl_position, (b.positions[k] - kMirror * a.positions[j]).norm());
    }
  }
  std::printf(
      "  mirror: max world rotation error %.3g, max position error %.3g m on a symmetric skeleton, "
      "%.3g m on SMPL's own (its rest offsets are not exactly symmetric)\n",
      worst_rotation, worst_position, smpl_position);
  EXPECT_LT(worst_rotation, 1e-9);
  EXPECT_LT(worst_position, 1e-9);
  // SMPL's own offsets are not symmetric: the positions are off, but by no more than the
  // asymmetry |o_partner - M o| summed down each chain (rotations preserve lengths).
  std::vector<double> chain(kSmplJointCount, 0.0);
  double bound = 0.0;
  for (int j = 0; j < kSmplJointCount; ++j) {
    const double asymmetry =
        (smpl_skeleton().offsets[partner[j]] - kMirror * smpl_skeleton().offsets[j]).norm();
    chain[j] = asymmetry + (j > 0 ? chain[smpl_skeleton().parents[j]] : 0.0);
    bound = std::max(bound, chain[j]);
  }
  std::printf("  mirror: SMPL's offset asymmetry summed along a chain: at most %.3g m\n", bound);
  EXPECT_GT(smpl_position, 1e-3);
  EXPECT_LE(smpl_position, bound + 1e-12);
}

TEST(Mirror, RejectsABadClip) {
  Clip c = random_clip(3, 30.0, 1);
  c.rotation(1, 4).x() = std::nan("");
  EXPECT_THROW(mirror_clip(c), Error);
}

TEST(Resample, EverySubsamplingPhaseIsADifferentSetOfInputFrames) {
  const Clip c = random_clip(41, 120.0, 5);  // frames 0..40
  std::vector<int> used(c.frames(), 0);
  for (int phase = 0; phase < 4; ++phase) {
    const Clip p = resample(c, 30.0, phase / 120.0);
    // Frames phase, phase + 4, ... up to 40.
    ASSERT_EQ(p.frames(), (40 - phase) / 4 + 1) << phase;
    EXPECT_DOUBLE_EQ(p.fps, 30.0);
    for (int k = 0; k < p.frames(); ++k) {
      const int i = phase + 4 * k;
      ++used[i];
      EXPECT_LT((p.trans[k] - c.trans[i]).norm(), 1e-12) << phase << " " << k;
      for (int j = 0; j < kSmplJointCount; ++j)
        EXPECT_LT((axis_angle_to_matrix(p.rotation(k, j)) - axis_angle_to_matrix(c.rotation(i, j)))
                      .cwiseAbs()
                      .maxCoeff(),
                  1e-12)
            << phase << " " << k << " " << j;
    }
  }
  for (int i = 0; i < c.frames(); ++i) EXPECT_EQ(used[i], 1) << "input frame " << i;
}

TEST(Resample, StartZeroIsThePlainResampleAndAStartOutsideTheClipIsAnError) {
  const Clip c = random_clip(37, 120.005, 8);
  const Clip a = resample(c, 30.0), b = resample(c, 30.0, 0.0);
  EXPECT_EQ(a.trans, b.trans);
  EXPECT_EQ(a.rotations, b.rotations);
  // Between frames: interpolated (half-way between input frames 2 and 3).
  const Clip half = resample(c, 30.0, 2.5 / 120.005);
  EXPECT_LT((half.trans[0] - 0.5 * (c.trans[2] + c.trans[3])).norm(), 1e-9);
  EXPECT_THROW(resample(c, 30.0, -0.01), Error);
  EXPECT_THROW(resample(c, 30.0, 1.0), Error);  // the clip lasts 0.3 s
  EXPECT_THROW(resample(c, 30.0, std::nan("")), Error);
  // A start at the last frame gives that one frame.
  EXPECT_EQ(resample(c, 30.0, 36 / 120.005).frames(), 1);
}

}  // namespace
}  // namespace dancelm
