// Retargeting on synthetic rigs: a Blender-like rig (Z up, centimetres, non-identity rest
// frames, an extra root bone, an A-pose arm) moved onto SMPL and back.
#include <gtest/gtest.h>

#include <random>

#include "base/error.h"
#include "motion/retarget.h"

namespace dancelm {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

Mat3 random_rotation(std::mt19937& rng, double max_angle = 3.1) {
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  Vec3 axis(uniform(rng), uniform(rng), uniform(rng));
  return axis_angle_to_matrix(axis.normalized() * max_angle * std::abs(uniform(rng)));
}

Mat3 about_z(double degrees) {
  return Eigen::AngleAxisd(degrees * kDeg, Vec3::UnitZ()).toRotationMatrix();
}

// A rig built from SMPL's rest pose: joint 0 is an extra "root" bone on the floor, then the
// 24 SMPL joints named "rig_<smpl name>", then an unmapped leaf under the left hand. The left
// arm hangs 50 degrees down (A-pose) when `a_pose`; axes are Blender's, units centimetres,
// rest orientations random (as Blender bone rolls are).
struct TestRig {
  RigSkeleton skeleton;
  SmplJointMap map;
};

TestRig make_rig(bool a_pose, unsigned seed) {
  std::mt19937 rng(seed);
  const Skeleton& smpl = smpl_skeleton();
  std::vector<Vec3> rest = smpl.rest_positions();
  if (a_pose) {
    const int shoulder = smpl.find("left_shoulder");
    for (const char* name : {"left_elbow", "left_wrist", "left_hand"}) {
      const int j = smpl.find(name);
      rest[j] = rest[shoulder] + about_z(-50) * (rest[j] - rest[shoulder]);
    }
  }
  const Mat3 to_rig = blender_to_smpl_axes().transpose();
  TestRig rig;
  auto add = [&](const std::string& name, int parent, const Vec3& smpl_position) {
    rig.skeleton.names.push_back(name);
    rig.skeleton.parents.push_back(parent);
    rig.skeleton.rest_positions.push_back(100.0 * (to_rig * smpl_position));
    rig.skeleton.rest_orientations.push_back(random_rotation(rng));
  };
  add("root", -1, Vec3(0, -0.95, 0));
  for (int j = 0; j < kSmplJointCount; ++j)
    add("rig_" + smpl.names[j], smpl.parents[j] + 1, rest[j]);
  add("left_hand_tip", smpl.find("left_hand") + 1, rest[smpl.find("left_hand")] + Vec3(0.05, 0, 0));
  for (int j = 0; j < kSmplJointCount; ++j) rig.map.rig_joints[j] = "rig_" + smpl.names[j];
  rig.map.axis_conversion = blender_to_smpl_axes();
  rig.map.unit_scale = 0.01;
  return rig;
}

RigMotion random_motion(const RigSkeleton& rig, int frames, unsigned seed, bool unmapped_at_rest) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uniform(-100.0, 100.0);
  RigMotion motion;
  motion.fps = 30.0;
  for (int t = 0; t < frames; ++t) {
    motion.root_positions.emplace_back(uniform(rng), uniform(rng), uniform(rng));
    for (int j = 0; j < rig.size(); ++j) {
      const bool unmapped = rig.names[j] == "root" || rig.names[j] == "left_hand_tip";
      motion.local_rotations.push_back(unmapped && unmapped_at_rest ? Mat3::Identity()
                                                                    : random_rotation(rng, 1.5));
    }
  }
  return motion;
}

double max_difference(const Mat3& a, const Mat3& b) { return (a - b).cwiseAbs().maxCoeff(); }

TEST(Retarget, BoneDirectionsFollowTheRigOnEveryMappedBone) {
  const TestRig rig = make_rig(true, 1);
  const Retarget retarget(rig.skeleton, rig.map, "test rig");
  const RigMotion motion = random_motion(rig.skeleton, 10, 2, false);
  const Clip clip = retarget.to_smpl(motion);
  const Skeleton& smpl = smpl_skeleton();
  double worst = 1.0;
  for (int t = 0; t < clip.frames(); ++t) {
    const WorldPose pose = retarget.rig_pose(motion, t);
    const std::vector<Vec3> joints = clip_joint_positions(clip, t);
    // Translation: the rig's pelvis, in SMPL axes and metres.
    EXPECT_LT((clip.trans[t] - 0.01 * (blender_to_smpl_axes() * pose.positions[1])).norm(), 1e-9);
    for (int j = 1; j < kSmplJointCount; ++j) {
      const int p = smpl.parents[j];
      if (smpl.children(p).size() != 1) continue;  // single-child bones are matched exactly
      const Vec3 rig_bone =
          blender_to_smpl_axes() * (pose.positions[j + 1] - pose.positions[p + 1]);
      const Vec3 smpl_bone = joints[j] - joints[p];
      worst = std::min(worst, rig_bone.normalized().dot(smpl_bone.normalized()));
    }
  }
  EXPECT_GT(worst, 1.0 - 1e-9);
}

TEST(Retarget, RoundTripRigToSmplAndBackOnMappedJoints) {
  const TestRig rig = make_rig(true, 3);
  const Retarget retarget(rig.skeleton, rig.map, "test rig");
  // Unmapped joints moving: world rotations of mapped joints and the pelvis position come
  // back; with unmapped joints at rest, every local rotation and the root come back.
  for (bool unmapped_at_rest : {false, true}) {
    const RigMotion motion = random_motion(rig.skeleton, 8, 4, unmapped_at_rest);
    const RigMotion back = retarget.from_smpl(retarget.to_smpl(motion));
    ASSERT_EQ(back.frames(), motion.frames());
    const int joints = rig.skeleton.size();
    double worst_world = 0.0, worst_local = 0.0, worst_pelvis = 0.0, worst_root = 0.0;
    for (int t = 0; t < motion.frames(); ++t) {
      const WorldPose a = retarget.rig_pose(motion, t), b = retarget.rig_pose(back, t);
      for (int j = 1; j <= kSmplJointCount; ++j) {
        worst_world = std::max(worst_world, max_difference(a.rotations[j], b.rotations[j]));
        worst_local = std::max(worst_local, max_difference(motion.local_rotations[t * joints + j],
                                                           back.local_rotations[t * joints + j]));
      }
      worst_pelvis = std::max(worst_pelvis, (a.positions[1] - b.positions[1]).norm());
      worst_root = std::max(worst_root, (motion.root_positions[t] - back.root_positions[t]).norm());
    }
    EXPECT_LT(worst_world, 1e-9);
    EXPECT_LT(worst_pelvis, 1e-9);
    if (unmapped_at_rest) {
      EXPECT_LT(worst_local, 1e-9);
      EXPECT_LT(worst_root, 1e-9);
    }
  }
}

TEST(Retarget, RoundTripSmplToRigAndBack) {
  const TestRig rig = make_rig(true, 5);
  const Retarget retarget(rig.skeleton, rig.map, "test rig");
  std::mt19937 rng(6);
  Clip clip = Clip::at_rest(6, 60.0);
  for (int t = 0; t < clip.frames(); ++t) {
    clip.trans[t] = Vec3(0.1 * t, 0.9, -0.2 * t);
    for (int j = 0; j < kSmplJointCount; ++j)
      clip.rotation(t, j) = matrix_to_axis_angle(random_rotation(rng));
  }
  const Clip back = retarget.to_smpl(retarget.from_smpl(clip));
  EXPECT_DOUBLE_EQ(back.fps, 60.0);
  for (int t = 0; t < clip.frames(); ++t) {
    EXPECT_LT((back.trans[t] - clip.trans[t]).norm(), 1e-9);
    for (int j = 0; j < kSmplJointCount; ++j)
      EXPECT_LT(max_difference(axis_angle_to_matrix(back.rotation(t, j)),
                               axis_angle_to_matrix(clip.rotation(t, j))),
                1e-9);
  }
}

TEST(Retarget, RestPoseDifferenceIsCorrectedNotCopied) {
  // The rig's arm hangs 50 degrees down at rest; raising it to horizontal on the rig must
  // give SMPL (whose rest is a T-pose) an arm at its own rest direction, not one raised
  // 50 degrees above the horizontal, and the rig at rest must put SMPL's arm down.
  const TestRig rig = make_rig(true, 7);
  const Retarget retarget(rig.skeleton, rig.map, "test rig");
  const int joints = rig.skeleton.size();
  RigMotion motion;
  motion.root_positions.assign(2, Vec3(0, 0, 95));
  motion.local_rotations.assign(2 * joints, Mat3::Identity());
  const int shoulder = rig.skeleton.find("rig_left_shoulder");
  const Mat3 raise_in_rig =
      blender_to_smpl_axes().transpose() * about_z(50) * blender_to_smpl_axes();
  const Mat3& rest = rig.skeleton.rest_orientations[shoulder];
  motion.local_rotations[joints + shoulder] = rest.transpose() * raise_in_rig * rest;
  const Clip clip = retarget.to_smpl(motion);

  const Skeleton& smpl = smpl_skeleton();
  const int s = smpl.find("left_shoulder"), e = smpl.find("left_elbow");
  const Vec3 smpl_rest_bone = smpl.offsets[e].normalized();
  const auto at_rest = clip_joint_positions(clip, 0), raised = clip_joint_positions(clip, 1);
  EXPECT_GT((raised[e] - raised[s]).normalized().dot(smpl_rest_bone), 1.0 - 1e-9);
  // At rest SMPL's arm hangs along the rig's A-pose arm; the rest alignment of a one-child
  // joint is the minimal rotation between the two rest bones (50 degrees about Z, seen
  // from a bone that is not quite perpendicular to Z).
  const Vec3 a_pose_bone = about_z(-50) * smpl_rest_bone;
  EXPECT_GT((at_rest[e] - at_rest[s]).normalized().dot(a_pose_bone), 1.0 - 1e-9);
  EXPECT_NEAR(matrix_to_axis_angle(retarget.alignment(s)).norm(),
              std::acos(a_pose_bone.dot(smpl_rest_bone)), 1e-9);
  EXPECT_GT(std::acos(a_pose_bone.dot(smpl_rest_bone)) / kDeg, 49.0);
}

TEST(Retarget, SmplOntoItselfIsTheIdentity) {
  SmplJointMap map;
  map.rig_joints = smpl_skeleton().names;
  const Retarget retarget(rig_from_skeleton(smpl_skeleton()), map, "smpl");
  std::mt19937 rng(8);
  RigMotion motion;
  motion.root_positions = {Vec3(0.1, 0.9, 0.3)};
  for (int j = 0; j < kSmplJointCount; ++j) motion.local_rotations.push_back(random_rotation(rng));
  const Clip clip = retarget.to_smpl(motion);
  for (int j = 0; j < kSmplJointCount; ++j) {
    EXPECT_LT(max_difference(retarget.alignment(j), Mat3::Identity()), 1e-12);
    EXPECT_LT(max_difference(axis_angle_to_matrix(clip.rotation(0, j)), motion.local_rotations[j]),
              1e-9);
  }
  EXPECT_EQ(retarget.mapped_smpl_joints().size(), 24u);
}

TEST(Retarget, UnmappedSmplJointsStayAtRest) {
  TestRig rig = make_rig(false, 9);
  for (const char* name : {"spine2", "left_collar", "right_hand"})
    rig.map.rig_joints[smpl_joint_index(name)] = "";
  const Retarget retarget(rig.skeleton, rig.map, "test rig");
  const Clip clip = retarget.to_smpl(random_motion(rig.skeleton, 3, 10, false));
  for (int t = 0; t < clip.frames(); ++t)
    for (const char* name : {"spine2", "left_collar", "right_hand"})
      EXPECT_LT(clip.rotation(t, smpl_joint_index(name)).norm(), 1e-12) << name;
  EXPECT_EQ(retarget.mapped_smpl_joints().size(), 21u);
  EXPECT_EQ(retarget.rig_joint(smpl_joint_index("spine2")), -1);
}

std::string error_of_map(const TestRig& rig) {
  try {
    Retarget(rig.skeleton, rig.map, "bad rig");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(Retarget, BadRigsAndMapsAreClearErrors) {
  TestRig rig = make_rig(false, 11);
  rig.map.rig_joints[4] = "no_such_bone";
  EXPECT_NE(error_of_map(rig).find("'left_knee' is mapped to 'no_such_bone'"), std::string::npos)
      << error_of_map(rig);
  rig = make_rig(false, 11);
  rig.map.rig_joints[0] = "";
  EXPECT_NE(error_of_map(rig).find("pelvis"), std::string::npos);
  rig = make_rig(false, 11);
  rig.map.rig_joints[5] = rig.map.rig_joints[4];
  EXPECT_NE(error_of_map(rig).find("mapped to both"), std::string::npos);
  rig = make_rig(false, 11);
  rig.map.axis_conversion(0, 0) = -1;  // a reflection
  EXPECT_NE(error_of_map(rig).find("axis conversion"), std::string::npos);
  rig = make_rig(false, 11);
  rig.map.unit_scale = 0;
  EXPECT_NE(error_of_map(rig).find("unit scale"), std::string::npos);
  rig = make_rig(false, 11);
  rig.skeleton.rest_orientations[3] *= 2.0;
  EXPECT_NE(error_of_map(rig).find("rest orientation of rig joint 'rig_right_hip'"),
            std::string::npos);
  rig = make_rig(false, 11);
  rig.skeleton.parents[2] = 5;
  EXPECT_NE(error_of_map(rig).find("parent"), std::string::npos);

  rig = make_rig(false, 11);
  const Retarget retarget(rig.skeleton, rig.map, "good rig");
  RigMotion motion = random_motion(rig.skeleton, 2, 12, false);
  motion.local_rotations.pop_back();
  EXPECT_THROW(retarget.to_smpl(motion), Error);
  motion = random_motion(rig.skeleton, 2, 12, false);
  motion.local_rotations[7](1, 1) = std::nan("");
  EXPECT_THROW(retarget.to_smpl(motion), Error);
  Clip clip = Clip::at_rest(2, 30);
  clip.trans[1].x() = std::nan("");
  EXPECT_THROW(retarget.from_smpl(clip), Error);
}

}  // namespace
}  // namespace dancelm
