// Retargeting onto rigs not shaped like SMPL: chains of bones sharing one SMPL joint (a neck
// of two bones, a twist bone), a spine with fewer bones, a control whose pivot is not at its
// joint (position joints), joints with nothing mapped below (rest bone directions), root
// translation scaled by leg length and kept in place.
#include <gtest/gtest.h>

#include <map>
#include <random>

#include "base/error.h"
#include "motion/retarget.h"

namespace dancelm {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

Mat3 random_rotation(std::mt19937& rng, double max_angle) {
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  Vec3 axis(uniform(rng), uniform(rng), uniform(rng));
  return axis_angle_to_matrix(axis.normalized() * max_angle * std::abs(uniform(rng)));
}

// A rig described in SMPL's axes and metres, converted to Blender's axes and centimetres,
// with random bone rolls. Bones are added parents first.
struct RigBuilder {
  RigSkeleton skeleton;
  SmplJointMap map;
  std::mt19937 rng{7};
  double scale = 1.0;  // the rig's size relative to SMPL

  RigBuilder() {
    map.axis_conversion = blender_to_smpl_axes();
    map.unit_scale = 0.01;
  }
  void add(const std::string& name, const std::string& parent, const Vec3& smpl_position,
           const Vec3& direction) {
    const Mat3 to_rig = blender_to_smpl_axes().transpose();
    skeleton.names.push_back(name);
    skeleton.parents.push_back(parent.empty() ? -1 : skeleton.find(parent));
    skeleton.rest_positions.push_back(100.0 * scale * (to_rig * smpl_position));
    skeleton.rest_orientations.push_back(random_rotation(rng, 3.1));
    skeleton.rest_directions.push_back(to_rig * direction.normalized());
  }
  void map_joint(const std::string& smpl_name, const std::string& rig_name) {
    map.rig_joints[smpl_skeleton().find(smpl_name)] = rig_name;
  }
};

// SMPL's own proportions, named "rig_<joint>", with an extra root bone; `skip` drops SMPL
// joints (their children hang from the dropped joint's parent); `neck_chain` splits the
// neck into two bones (rig_neck, rig_neck_upper), `twist` adds a twist bone half-way along
// the left upper arm (rig_left_shoulder_twist).
RigBuilder smpl_like(const std::vector<std::string>& skip, bool neck_chain, bool twist) {
  const Skeleton& smpl = smpl_skeleton();
  const std::vector<Vec3> rest = smpl.rest_positions();
  RigBuilder b;
  b.add("root", "", Vec3(0, -0.95, 0), Vec3::UnitZ());
  std::map<int, std::string> bone_of;
  auto skipped = [&](int j) {
    return std::find(skip.begin(), skip.end(), smpl.names[j]) != skip.end();
  };
  for (int j = 0; j < kSmplJointCount; ++j) {
    int p = smpl.parents[j];
    while (p >= 0 && skipped(p)) p = smpl.parents[p];
    if (skipped(j)) continue;
    const std::vector<int> kids = smpl.children(j);
    const Vec3 direction =
        kids.empty() ? Vec3(rest[j] - rest[smpl.parents[j]]) : Vec3(rest[kids[0]] - rest[j]);
    const std::string name = "rig_" + smpl.names[j];
    b.add(name, p < 0 ? "root" : bone_of[p], rest[j], direction);
    bone_of[j] = name;
    b.map_joint(smpl.names[j], name);
    if (neck_chain && smpl.names[j] == "neck") {
      const Vec3 mid = 0.5 * (rest[j] + rest[smpl.find("head")]);
      b.add("rig_neck_upper", name, mid, direction);
      bone_of[j] = "rig_neck_upper";
    }
    if (twist && smpl.names[j] == "left_shoulder") {
      const Vec3 mid = 0.5 * (rest[j] + rest[smpl.find("left_elbow")]);
      b.add("rig_left_shoulder_twist", name, mid, direction);
      bone_of[j] = "rig_left_shoulder_twist";
    }
  }
  if (neck_chain) b.map.chains[smpl.find("neck")] = {"rig_neck_upper"};
  if (twist) b.map.chains[smpl.find("left_shoulder")] = {"rig_left_shoulder_twist"};
  return b;
}

Clip random_clip(int frames, unsigned seed, double max_angle) {
  std::mt19937 rng(seed);
  Clip clip = Clip::at_rest(frames, 30.0);
  for (int t = 0; t < frames; ++t) {
    clip.trans[t] = Vec3(0.1 * t, 0.9 + 0.01 * t, -0.05 * t);
    for (int j = 0; j < kSmplJointCount; ++j)
      clip.rotation(t, j) = matrix_to_axis_angle(random_rotation(rng, max_angle));
  }
  return clip;
}

double max_difference(const Mat3& a, const Mat3& b) { return (a - b).cwiseAbs().maxCoeff(); }

// World delta (posed world * rest^-1) of a rig joint, in SMPL axes.
Mat3 delta_of(const Retarget& r, const WorldPose& pose, int joint) {
  const Mat3& c = r.map().axis_conversion;
  return c * pose.rotations[joint] * r.rig().rest_orientations[joint].transpose() * c.transpose();
}

// Cosine between the rig's segment from SMPL joint j's place to SMPL joint k's and SMPL's.
double segment_cosine(const Retarget& r, const WorldPose& pose,
                      const std::vector<Vec3>& smpl_joints, int j, int k) {
  const Vec3 rig = r.map().axis_conversion *
                   (pose.positions[r.position_joint(k)] - pose.positions[r.position_joint(j)]);
  return rig.normalized().dot((smpl_joints[k] - smpl_joints[j]).normalized());
}

TEST(RetargetShapes, TwistChainKeepsDirectionsAndSplitsTheTwist) {
  RigBuilder b = smpl_like({}, true, true);
  const Retarget r(b.skeleton, b.map, "chain rig");
  const Skeleton& smpl = smpl_skeleton();
  const Clip clip = random_clip(6, 11, 1.2);
  const RigMotion motion = r.from_smpl(clip);
  const int neck = smpl.find("neck"), head = smpl.find("head"),
            shoulder = smpl.find("left_shoulder"), elbow = smpl.find("left_elbow");
  const int upper = b.skeleton.find("rig_neck_upper"),
            twist = b.skeleton.find("rig_left_shoulder_twist");
  double worst_cos = 1.0, worst_end = 0.0, worst_half = 0.0;
  for (int t = 0; t < clip.frames(); ++t) {
    const WorldPose pose = r.rig_pose(motion, t);
    const std::vector<Vec3> joints = clip_joint_positions(clip, t);
    for (int j = 1; j < kSmplJointCount; ++j)
      if (smpl.children(smpl.parents[j]).size() == 1)
        worst_cos = std::min(worst_cos, segment_cosine(r, pose, joints, smpl.parents[j], j));
    // The chain's last bone carries the SMPL joint's whole world rotation (aligned).
    Mat3 world_neck = Mat3::Identity(), world_shoulder = Mat3::Identity();
    for (int j = 0; j < kSmplJointCount; ++j) {
      Mat3 w = axis_angle_to_matrix(clip.rotation(t, j));
      const int p = smpl.parents[j];
      static std::vector<Mat3> world(kSmplJointCount);
      world[j] = p < 0 ? w : Mat3(world[p] * w);
      if (j == neck) world_neck = world[j];
      if (j == shoulder) world_shoulder = world[j];
    }
    worst_end = std::max(worst_end,
                         max_difference(delta_of(r, pose, upper) * r.alignment(neck), world_neck));
    worst_end = std::max(worst_end, max_difference(delta_of(r, pose, twist) * r.alignment(shoulder),
                                                   world_shoulder));
    // The first bone of the twist chain takes half of the twist: the twist bone's rotation
    // relative to it is a pure rotation about the bone's axis by half the total twist.
    const int first = r.rig_joint(shoulder);
    const Mat3 relative = delta_of(r, pose, first).transpose() * delta_of(r, pose, twist);
    const Vec3 axis = (r.map().axis_conversion *
                       (b.skeleton.rest_positions[twist] - b.skeleton.rest_positions[first]))
                          .normalized();
    const Eigen::AngleAxisd aa(relative);
    worst_half =
        std::max(worst_half, aa.angle() < 1e-9 ? 0.0 : 1.0 - std::abs(aa.axis().dot(axis)));
  }
  EXPECT_GT(worst_cos, 1.0 - 1e-9);
  EXPECT_LT(worst_end, 1e-9);
  EXPECT_LT(worst_half, 1e-9);
  (void)head;
  (void)elbow;
  // Reading the chain back gives the Clip again.
  const Clip back = r.to_smpl(motion);
  for (int t = 0; t < clip.frames(); ++t)
    for (int j = 0; j < kSmplJointCount; ++j)
      EXPECT_LT(max_difference(axis_angle_to_matrix(back.rotation(t, j)),
                               axis_angle_to_matrix(clip.rotation(t, j))),
                1e-9);
}

TEST(RetargetShapes, BendChainSpreadsTheRotationAndRoundTrips) {
  RigBuilder b = smpl_like({}, true, false);
  b.map.chain_modes[smpl_skeleton().find("neck")] = ChainMode::kBend;
  const Retarget r(b.skeleton, b.map, "bend rig");
  Clip clip = random_clip(3, 12, 0.0);
  const int neck = smpl_skeleton().find("neck");
  clip.rotation(1, neck) = Vec3(0.6, 0, 0);  // a 0.6 rad nod
  const RigMotion motion = r.from_smpl(clip);
  const WorldPose pose = r.rig_pose(motion, 1);
  const int first = r.rig_joint(neck), upper = r.chain(neck)[0];
  // Each of the two bones bends by half the nod.
  EXPECT_NEAR(Eigen::AngleAxisd(delta_of(r, pose, first)).angle(), 0.3, 1e-9);
  EXPECT_NEAR(
      Eigen::AngleAxisd(Mat3(delta_of(r, pose, first).transpose() * delta_of(r, pose, upper)))
          .angle(),
      0.3, 1e-9);
  const Clip back = r.to_smpl(motion);
  EXPECT_LT((back.rotation(1, neck) - clip.rotation(1, neck)).norm(), 1e-9);
}

TEST(RetargetShapes, SpineWithFewerBonesFoldsTheSkippedJoint) {
  RigBuilder b = smpl_like({"spine2"}, false, false);
  const Retarget r(b.skeleton, b.map, "short spine");
  const Skeleton& smpl = smpl_skeleton();
  EXPECT_EQ(r.unmapped_smpl_joints(), std::vector<std::string>{"spine2"});
  EXPECT_EQ(r.folded_smpl_joints(), std::vector<std::string>{"spine1"});
  const Clip clip = random_clip(6, 13, 0.8);
  const RigMotion motion = r.from_smpl(clip);
  const int spine1 = smpl.find("spine1"), spine3 = smpl.find("spine3");
  double worst_cos = 1.0, worst_spine3 = 0.0;
  for (int t = 0; t < clip.frames(); ++t) {
    const WorldPose pose = r.rig_pose(motion, t);
    const std::vector<Vec3> joints = clip_joint_positions(clip, t);
    worst_cos = std::min(worst_cos, segment_cosine(r, pose, joints, spine1, spine3));
    std::vector<Mat3> world(kSmplJointCount);
    for (int j = 0; j <= spine3; ++j) {
      const Mat3 w = axis_angle_to_matrix(clip.rotation(t, j));
      world[j] = smpl.parents[j] < 0 ? w : Mat3(world[smpl.parents[j]] * w);
    }
    worst_spine3 = std::max(
        worst_spine3, max_difference(delta_of(r, pose, r.rig_joint(spine3)) * r.alignment(spine3),
                                     world[spine3]));
  }
  EXPECT_GT(worst_cos, 1.0 - 1e-9);  // the bone points along SMPL's spine1 -> spine3
  EXPECT_LT(worst_spine3, 1e-9);     // and the chest keeps its world orientation
  // Without folding (what a rig with the joint would do to the skipped bend) it would not:
  const WorldPose pose = r.rig_pose(motion, 2);
  EXPECT_GT(max_difference(delta_of(r, pose, r.rig_joint(spine1)) * r.alignment(spine1),
                           axis_angle_to_matrix(clip.rotation(2, 0)) *
                               axis_angle_to_matrix(clip.rotation(2, spine1))),
            1e-3);
}

TEST(RetargetShapes, PositionJointsPlaceAControlThatPivotsElsewhere) {
  // The pelvis is driven by a "torso" control that sits 15 cm above the hips (Rigify's
  // pivot); the hips bone below it marks the pelvis's place.
  RigBuilder b;
  const Skeleton& smpl = smpl_skeleton();
  const std::vector<Vec3> rest = smpl.rest_positions();
  b.add("root", "", Vec3(0, -0.95, 0), Vec3::UnitZ());
  b.add("torso", "root", rest[0] + Vec3(0, 0.15, 0), Vec3::UnitY());
  b.add("hips_place", "torso", rest[0], Vec3::UnitY());
  for (int j = 1; j < kSmplJointCount; ++j) {
    const int p = smpl.parents[j];
    const std::vector<int> kids = smpl.children(j);
    const Vec3 direction = kids.empty() ? Vec3(rest[j] - rest[p]) : Vec3(rest[kids[0]] - rest[j]);
    b.add("rig_" + smpl.names[j], p == 0 ? "hips_place" : "rig_" + smpl.names[p], rest[j],
          direction);
    b.map_joint(smpl.names[j], "rig_" + smpl.names[j]);
  }
  b.map_joint("pelvis", "torso");
  b.map.position_joints[0] = "hips_place";
  const Retarget r(b.skeleton, b.map, "control rig");
  EXPECT_EQ(r.position_joint(0), b.skeleton.find("hips_place"));
  const Clip clip = random_clip(5, 14, 1.0);
  const RigMotion motion = r.from_smpl(clip);
  for (int t = 0; t < clip.frames(); ++t) {
    const WorldPose pose = r.rig_pose(motion, t);
    const Vec3 pelvis =
        0.01 * (blender_to_smpl_axes() * pose.positions[b.skeleton.find("hips_place")]);
    EXPECT_LT((pelvis - clip.trans[t]).norm(), 1e-9);
    // The torso turns with SMPL's pelvis (rest alignment is the identity for this rig).
    EXPECT_LT(max_difference(delta_of(r, pose, 1), axis_angle_to_matrix(clip.rotation(t, 0))),
              1e-9);
  }
  const Clip back = r.to_smpl(motion);
  for (int t = 0; t < clip.frames(); ++t) EXPECT_LT((back.trans[t] - clip.trans[t]).norm(), 1e-9);
}

TEST(RetargetShapes, LeavesAlignToTheirOwnBoneDirection) {
  // An A-pose left arm (hanging 45 degrees) whose hand is not mapped: the wrist has nothing
  // mapped below, so its alignment comes from its bone direction, not the identity that
  // would bend the hand 45 degrees off the forearm.
  const Skeleton& smpl = smpl_skeleton();
  std::vector<Vec3> rest = smpl.rest_positions();
  const int shoulder = smpl.find("left_shoulder");
  const Mat3 down = Eigen::AngleAxisd(-45 * kDeg, Vec3::UnitZ()).toRotationMatrix();
  for (const char* name : {"left_elbow", "left_wrist", "left_hand"}) {
    const int j = smpl.find(name);
    rest[j] = rest[shoulder] + down * (rest[j] - rest[shoulder]);
  }
  RigBuilder b;
  b.add("root", "", Vec3(0, -0.95, 0), Vec3::UnitZ());
  for (int j = 0; j < kSmplJointCount; ++j) {
    if (smpl.names[j] == "left_hand") continue;
    const int p = smpl.parents[j];
    Vec3 direction = smpl.names[j] == "left_wrist" ? Vec3(rest[j] - rest[p]) : Vec3::UnitY();
    b.add("rig_" + smpl.names[j], p < 0 ? "root" : "rig_" + smpl.names[p], rest[j], direction);
    b.map_joint(smpl.names[j], "rig_" + smpl.names[j]);
  }
  const Retarget r(b.skeleton, b.map, "A-pose rig");
  const int elbow = smpl.find("left_elbow"), wrist = smpl.find("left_wrist");
  // The wrist takes (nearly) its forearm's 45-degree correction; the rest of the difference
  // is SMPL's own hand, which bends a little off its forearm at rest.
  EXPECT_GT(Eigen::AngleAxisd(r.alignment(wrist)).angle(), 30 * kDeg);
  EXPECT_LT(Eigen::AngleAxisd(Mat3(r.alignment(elbow).transpose() * r.alignment(wrist))).angle(),
            15 * kDeg);
  const Clip clip = random_clip(4, 15, 1.0);
  const RigMotion motion = r.from_smpl(clip);
  const Mat3& c = blender_to_smpl_axes();
  for (int t = 0; t < clip.frames(); ++t) {
    const WorldPose pose = r.rig_pose(motion, t);
    const std::vector<Vec3> joints = clip_joint_positions(clip, t);
    const int w = r.rig_joint(wrist);
    const Vec3 hand = c * (pose.rotations[w] * b.skeleton.rest_orientations[w].transpose() *
                           b.skeleton.rest_directions[w]);
    const Vec3 smpl_hand = (joints[smpl.find("left_hand")] - joints[wrist]).normalized();
    EXPECT_GT(hand.normalized().dot(smpl_hand), 1.0 - 1e-9);
  }
  // Without rest directions (BVH) the wrist keeps the identity alignment, as before.
  RigSkeleton bvh_like = b.skeleton;
  bvh_like.rest_directions.clear();
  EXPECT_LT(
      max_difference(Retarget(bvh_like, b.map, "no directions").alignment(wrist), Mat3::Identity()),
      1e-12);
}

TEST(RetargetShapes, RootTranslationScalesWithLegLengthAndStaysInPlace) {
  RigBuilder b;
  b.scale = 2.0;  // a giant: legs twice SMPL's
  {
    RigBuilder base = smpl_like({}, false, false);
    b.map = base.map;
    b.skeleton = base.skeleton;
    for (Vec3& p : b.skeleton.rest_positions) p *= 2.0;
  }
  b.map.scale_root_by_legs = true;
  const Retarget r(b.skeleton, b.map, "giant");
  EXPECT_NEAR(r.root_scale(), 2.0, 1e-9);
  const Clip clip = random_clip(5, 16, 0.5);
  const RigMotion motion = r.from_smpl(clip);
  for (int t = 0; t < clip.frames(); ++t) {
    const WorldPose pose = r.rig_pose(motion, t);
    const Vec3 pelvis = 0.01 * (blender_to_smpl_axes() * pose.positions[r.rig_joint(0)]);
    EXPECT_LT((pelvis - 2.0 * clip.trans[t]).norm(), 1e-9);
  }
  const Clip back = r.to_smpl(motion);
  for (int t = 0; t < clip.frames(); ++t) EXPECT_LT((back.trans[t] - clip.trans[t]).norm(), 1e-9);

  b.map.in_place = true;
  const Retarget still(b.skeleton, b.map, "giant in place");
  const RigMotion stay = still.from_smpl(clip);
  const Vec3 rest = 0.01 * (blender_to_smpl_axes() * b.skeleton.rest_positions[still.rig_joint(0)]);
  for (int t = 0; t < clip.frames(); ++t) {
    const Vec3 pelvis =
        0.01 * (blender_to_smpl_axes() * still.rig_pose(stay, t).positions[still.rig_joint(0)]);
    EXPECT_NEAR(pelvis.x(), rest.x(), 1e-9);
    EXPECT_NEAR(pelvis.z(), rest.z(), 1e-9);
    EXPECT_NEAR(pelvis.y(), 2.0 * clip.trans[t].y(), 1e-9);  // the height still moves
  }
}

TEST(RetargetShapes, ParentOverridesMakeABoneFollowALaterOne) {
  // "copy" is listed before "control" but follows it (a Copy Transforms constraint); the arm
  // hangs from "copy". Without the override the arm would not move with the control.
  RigBuilder b = smpl_like({}, false, false);
  const int collar = smpl_skeleton().find("left_collar");
  const std::string shoulder = "rig_left_shoulder";
  RigSkeleton& k = b.skeleton;
  const int spine3 = k.find("rig_spine3");
  // Insert "copy" (at the collar's place) right after spine3 and reparent the shoulder to it.
  auto insert = [&](int at, const std::string& name, int parent, int like) {
    k.names.insert(k.names.begin() + at, name);
    k.parents.insert(k.parents.begin() + at, parent);
    k.rest_positions.insert(k.rest_positions.begin() + at, k.rest_positions[like]);
    k.rest_orientations.insert(k.rest_orientations.begin() + at, k.rest_orientations[like]);
    k.rest_directions.insert(k.rest_directions.begin() + at, k.rest_directions[like]);
    for (size_t j = 0; j < k.parents.size(); ++j)
      if (static_cast<int>(j) != at && k.parents[j] >= at) ++k.parents[j];
  };
  insert(spine3 + 1, "copy", spine3, k.find("rig_left_collar"));
  k.parents[k.find(shoulder)] = k.find("copy");
  b.map.parent_overrides = {{"copy", "rig_left_collar"}};
  const Retarget r(b.skeleton, b.map, "override rig");
  const Clip clip = random_clip(4, 17, 1.0);
  const RigMotion motion = r.from_smpl(clip);
  for (int t = 0; t < clip.frames(); ++t) {
    const WorldPose pose = r.rig_pose(motion, t);
    const int c = k.find("copy"), l = k.find("rig_left_collar");
    EXPECT_LT(max_difference(pose.rotations[c] * k.rest_orientations[c].transpose(),
                             pose.rotations[l] * k.rest_orientations[l].transpose()),
              1e-9);
    EXPECT_LT((pose.positions[c] - pose.positions[l]).norm(), 1e-9);
    const std::vector<Vec3> joints = clip_joint_positions(clip, t);
    EXPECT_GT(segment_cosine(r, pose, joints, smpl_skeleton().find("left_shoulder"),
                             smpl_skeleton().find("left_elbow")),
              1.0 - 1e-9);
  }
  (void)collar;
  b.map.parent_overrides = {{"rig_spine3", "rig_left_elbow"}};
  try {
    Retarget(b.skeleton, b.map, "loop");
    ADD_FAILURE() << "a loop must be an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("makes a loop"), std::string::npos) << e.what();
  }
}

TEST(RetargetShapes, BadChainsAndPositionJointsAreClearErrors) {
  auto error_of = [](const RigBuilder& b) {
    try {
      Retarget(b.skeleton, b.map, "bad rig");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  const int neck = smpl_skeleton().find("neck");
  RigBuilder b = smpl_like({}, true, false);
  b.map.chains[neck] = {"nope"};
  EXPECT_NE(error_of(b).find("the chain of SMPL 'neck' names 'nope'"), std::string::npos)
      << error_of(b);
  b.map.chains[neck] = {"rig_left_knee"};
  EXPECT_NE(error_of(b).find("is not below"), std::string::npos) << error_of(b);
  b.map.chains[neck] = {"rig_head"};  // already drives SMPL's head
  EXPECT_NE(error_of(b).find("mapped to both"), std::string::npos) << error_of(b);
  b.map.chains[neck] = {"rig_neck_upper"};
  b.map.position_joints[neck] = "missing_bone";
  EXPECT_NE(error_of(b).find("position joint of SMPL 'neck'"), std::string::npos) << error_of(b);
  b.map.position_joints[neck] = "";
  b.skeleton.rest_directions.pop_back();
  EXPECT_NE(error_of(b).find("rest directions"), std::string::npos) << error_of(b);
  RigBuilder legless = smpl_like({"left_knee", "right_knee"}, false, false);
  legless.map.scale_root_by_legs = true;
  EXPECT_NE(error_of(legless).find("needs a leg's hip, knee and ankle"), std::string::npos)
      << error_of(legless);
}

}  // namespace
}  // namespace dancelm
