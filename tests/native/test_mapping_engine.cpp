// The mapping engine on skeletons it was not written for, built here with the naming and
// proportions of Unreal's mannequin (3- and 5-bone spines, twist bones as leaves), a VRoid/VRM
// humanoid, an Auto-Rig Pro deform rig, a rig with twist bones inside its limbs, one without
// collars, one whose side names lie, one in a left-handed axis system and one 100x scaled:
// every joint mapped as expected, a real CMU take retargeted onto each and read back matches
// in FK (bone directions, cosine >= 0.99), keys come back exactly; non-humanoids are refused
// naming what is missing; the names are read as the rules say.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <map>

#include "base/error.h"
#include "bvh/bvh_clip.h"
#include "mapping/bone_names.h"
#include "mapping/skeleton_map.h"
#include "motion/retarget.h"

namespace dancelm {
namespace {

Vec3 smpl_at(const std::string& joint) {
  static const std::vector<Vec3> rest = smpl_skeleton().rest_positions();
  return rest[smpl_joint_index(joint)];
}

Vec3 lerp(const Vec3& a, const Vec3& b, double t) { return a + (b - a) * t; }

// A skeleton built in SMPL's space (metres, Y up, facing +Z, left +X), then turned into the
// rig's own axes and unit: rig position = scale * axes * SMPL position. `expect` is the map
// the engine must find (SMPL joint -> bone).
struct TestRig {
  std::string label;
  SkeletonInput in;
  std::map<std::string, std::string> expect;
  Mat3 axes = Mat3::Identity();
  double scale = 1.0;

  void add(const std::string& name, const std::string& parent, const Vec3& smpl_position,
           const std::string& smpl_joint = "") {
    int p = -1;
    for (int k = 0; k < in.size(); ++k)
      if (in.names[k] == parent) p = k;
    ASSERT_TRUE(parent.empty() || p >= 0) << parent;
    in.names.push_back(name);
    in.parents.push_back(p);
    in.rest_positions.push_back(smpl_position);
    if (!smpl_joint.empty()) expect[smpl_joint] = name;
  }
  // Applies the axes and scale (call once, after adding every bone).
  void finish() {
    for (auto& p : in.rest_positions) p = scale * (axes * p);
  }
};

// Blender's axes (Z up, facing -Y, left +X) as a map from SMPL's.
Mat3 blender_axes() { return blender_to_smpl_axes().transpose(); }

// Unreal's mannequin: root on the floor, pelvis, spine_01..spine_0N, neck_01, head, clavicles,
// twist bones as leaves beside the limbs, IK bones under the root; centimetres, Z up.
TestRig unreal(int spine_bones) {
  TestRig r;
  r.label = "unreal" + std::to_string(spine_bones);
  const Vec3 floor(0, smpl_at("left_ankle").y() - 0.08, 0);
  r.add("root", "", floor);
  r.add("pelvis", "root", smpl_at("pelvis"), "pelvis");
  std::string below = "pelvis";
  for (int k = 1; k <= spine_bones; ++k) {
    const std::string name = "spine_0" + std::to_string(k);
    r.add(name, below, lerp(smpl_at("pelvis"), smpl_at("spine3"), double(k) / spine_bones));
    below = name;
  }
  // Five bones share out as 1, 2, 2: spine2 = spine_02 (+ spine_03), spine3 = spine_04 (+ the
  // chest, spine_05, where the arms and the neck branch off).
  r.expect["spine1"] = "spine_01";
  r.expect["spine2"] = "spine_02";
  r.expect["spine3"] = spine_bones == 5 ? "spine_04" : below;
  r.add("neck_01", below, smpl_at("neck"), "neck");
  r.add("head", "neck_01", smpl_at("head"), "head");
  for (const auto& [s, side] : {std::pair{"l", "left"}, std::pair{"r", "right"}}) {
    const std::string S = s, sd = side;
    r.add("clavicle_" + S, below, smpl_at(sd + "_collar"), sd + "_collar");
    r.add("upperarm_" + S, "clavicle_" + S, smpl_at(sd + "_shoulder"), sd + "_shoulder");
    r.add("upperarm_twist_01_" + S, "upperarm_" + S,
          lerp(smpl_at(sd + "_shoulder"), smpl_at(sd + "_elbow"), 0.5));
    r.add("lowerarm_" + S, "upperarm_" + S, smpl_at(sd + "_elbow"), sd + "_elbow");
    r.add("lowerarm_twist_01_" + S, "lowerarm_" + S,
          lerp(smpl_at(sd + "_elbow"), smpl_at(sd + "_wrist"), 0.5));
    r.add("hand_" + S, "lowerarm_" + S, smpl_at(sd + "_wrist"), sd + "_wrist");
    r.add("thumb_01_" + S, "hand_" + S,
          lerp(smpl_at(sd + "_wrist"), smpl_at(sd + "_hand"), 0.4) + Vec3(0, 0, 0.03));
    r.add("index_01_" + S, "hand_" + S, smpl_at(sd + "_hand") + Vec3(0, 0, 0.02));
    r.add("middle_01_" + S, "hand_" + S, smpl_at(sd + "_hand"), sd + "_hand");
    r.add("thigh_" + S, "pelvis", smpl_at(sd + "_hip"), sd + "_hip");
    r.add("thigh_twist_01_" + S, "thigh_" + S,
          lerp(smpl_at(sd + "_hip"), smpl_at(sd + "_knee"), 0.5));
    r.add("calf_" + S, "thigh_" + S, smpl_at(sd + "_knee"), sd + "_knee");
    r.add("calf_twist_01_" + S, "calf_" + S,
          lerp(smpl_at(sd + "_knee"), smpl_at(sd + "_ankle"), 0.5));
    r.add("foot_" + S, "calf_" + S, smpl_at(sd + "_ankle"), sd + "_ankle");
    r.add("ball_" + S, "foot_" + S, smpl_at(sd + "_foot"), sd + "_foot");
  }
  r.add("ik_foot_root", "root", floor);
  r.add("ik_foot_l", "ik_foot_root", smpl_at("left_ankle"));
  r.add("ik_foot_r", "ik_foot_root", smpl_at("right_ankle"));
  r.add("ik_hand_root", "root", floor);
  r.add("ik_hand_gun", "ik_hand_root", smpl_at("right_wrist"));
  r.add("ik_hand_l", "ik_hand_gun", smpl_at("left_wrist"));
  // Unreal: Z up, the mannequin facing +Y, centimetres.
  r.axes << -1, 0, 0,  //
      0, 0, 1,         //
      0, 1, 0;
  r.scale = 100.0;
  r.finish();
  return r;
}

// VRoid/VRM: J_Bip_C_/L_/R_ names, Hips, Spine, Chest, UpperChest, hair and face bones; metres,
// Y up, facing -Z (VRM 0.x).
TestRig vroid(bool collars = true) {
  TestRig r;
  r.label = collars ? "vroid" : "vroid_no_collars";
  r.add("Root", "", Vec3(0, smpl_at("left_ankle").y() - 0.07, 0));
  r.add("J_Bip_C_Hips", "Root", smpl_at("pelvis"), "pelvis");
  r.add("J_Bip_C_Spine", "J_Bip_C_Hips", smpl_at("spine1"), "spine1");
  r.add("J_Bip_C_Chest", "J_Bip_C_Spine", smpl_at("spine2"), "spine2");
  r.add("J_Bip_C_UpperChest", "J_Bip_C_Chest", smpl_at("spine3"), "spine3");
  r.add("J_Bip_C_Neck", "J_Bip_C_UpperChest", smpl_at("neck"), "neck");
  r.add("J_Bip_C_Head", "J_Bip_C_Neck", smpl_at("head"), "head");
  r.add("J_Adj_L_FaceEye", "J_Bip_C_Head", smpl_at("head") + Vec3(0.03, 0.06, 0.08));
  r.add("J_Sec_Hair1_01", "J_Bip_C_Head", smpl_at("head") + Vec3(0, 0.15, -0.05));
  r.add("J_Sec_Hair2_01", "J_Sec_Hair1_01", smpl_at("head") + Vec3(0, -0.1, -0.12));
  for (const auto& [S, side] : {std::pair{"L", "left"}, std::pair{"R", "right"}}) {
    const std::string p = std::string("J_Bip_") + S + "_", sd = side;
    std::string arm_parent = "J_Bip_C_UpperChest";
    if (collars) {
      r.add(p + "Shoulder", arm_parent, smpl_at(sd + "_collar"), sd + "_collar");
      arm_parent = p + "Shoulder";
    }
    r.add(p + "UpperArm", arm_parent, smpl_at(sd + "_shoulder"), sd + "_shoulder");
    r.add(p + "LowerArm", p + "UpperArm", smpl_at(sd + "_elbow"), sd + "_elbow");
    r.add(p + "Hand", p + "LowerArm", smpl_at(sd + "_wrist"), sd + "_wrist");
    r.add(p + "Thumb1", p + "Hand", lerp(smpl_at(sd + "_wrist"), smpl_at(sd + "_hand"), 0.3));
    r.add(p + "Index1", p + "Hand", smpl_at(sd + "_hand") + Vec3(0, 0, 0.02));
    r.add(p + "Middle1", p + "Hand", smpl_at(sd + "_hand"), sd + "_hand");
    r.add(p + "Middle2", p + "Middle1", smpl_at(sd + "_hand") * 1.05);
    r.add(p + "UpperLeg", "J_Bip_C_Hips", smpl_at(sd + "_hip"), sd + "_hip");
    r.add(p + "LowerLeg", p + "UpperLeg", smpl_at(sd + "_knee"), sd + "_knee");
    r.add(p + "Foot", p + "LowerLeg", smpl_at(sd + "_ankle"), sd + "_ankle");
    r.add(p + "ToeBase", p + "Foot", smpl_at(sd + "_foot"), sd + "_foot");
  }
  r.axes << -1, 0, 0,  // VRM 0.x faces -Z: a half turn about Y
      0, 1, 0,         //
      0, 0, -1;
  r.finish();
  return r;
}

// Auto-Rig Pro's deform bones: root.x is the hips, .x the middle, .l/.r the sides, the limb
// bones *_stretch with twist bones beside them; Blender axes, metres.
TestRig auto_rig_pro() {
  TestRig r;
  r.label = "auto_rig_pro";
  r.add("root.x", "", smpl_at("pelvis"), "pelvis");
  r.add("spine_01.x", "root.x", smpl_at("spine1"), "spine1");
  r.add("spine_02.x", "spine_01.x", smpl_at("spine2"), "spine2");
  r.add("spine_03.x", "spine_02.x", smpl_at("spine3"), "spine3");
  r.add("neck.x", "spine_03.x", smpl_at("neck"), "neck");
  r.add("head.x", "neck.x", smpl_at("head"), "head");
  r.add("jawbone.x", "head.x", smpl_at("head") + Vec3(0, -0.05, 0.06));
  for (const auto& [s, side] : {std::pair{"l", "left"}, std::pair{"r", "right"}}) {
    const std::string x = std::string(".") + s, sd = side;
    r.add("shoulder" + x, "spine_03.x", smpl_at(sd + "_collar"), sd + "_collar");
    r.add("arm_stretch" + x, "shoulder" + x, smpl_at(sd + "_shoulder"), sd + "_shoulder");
    r.add("arm_twist" + x, "arm_stretch" + x,
          lerp(smpl_at(sd + "_shoulder"), smpl_at(sd + "_elbow"), 0.3));
    r.add("forearm_stretch" + x, "arm_stretch" + x, smpl_at(sd + "_elbow"), sd + "_elbow");
    r.add("forearm_twist" + x, "forearm_stretch" + x,
          lerp(smpl_at(sd + "_elbow"), smpl_at(sd + "_wrist"), 0.7));
    r.add("hand" + x, "forearm_stretch" + x, smpl_at(sd + "_wrist"), sd + "_wrist");
    r.add("c_middle1_base" + x, "hand" + x, smpl_at(sd + "_hand"), sd + "_hand");
    r.add("thigh_stretch" + x, "root.x", smpl_at(sd + "_hip"), sd + "_hip");
    r.add("thigh_twist" + x, "thigh_stretch" + x,
          lerp(smpl_at(sd + "_hip"), smpl_at(sd + "_knee"), 0.3));
    r.add("leg_stretch" + x, "thigh_stretch" + x, smpl_at(sd + "_knee"), sd + "_knee");
    r.add("foot" + x, "leg_stretch" + x, smpl_at(sd + "_ankle"), sd + "_ankle");
    r.add("toes_01" + x, "foot" + x, smpl_at(sd + "_foot"), sd + "_foot");
  }
  r.axes = blender_axes();
  r.finish();
  return r;
}

// Twist bones inside the limbs (upper arm -> its twist -> forearm), a character's name before
// every bone, a 2-bone spine; Blender axes.
TestRig twist_chains() {
  TestRig r;
  r.label = "twist_chains";
  r.add("Alice_Hips", "", smpl_at("pelvis"), "pelvis");
  r.add("Alice_Spine", "Alice_Hips", smpl_at("spine1"), "spine1");
  r.add("Alice_Chest", "Alice_Spine", smpl_at("spine3"), "spine3");
  r.add("Alice_Neck", "Alice_Chest", smpl_at("neck"), "neck");
  r.add("Alice_Head", "Alice_Neck", smpl_at("head"), "head");
  r.add("Alice_HeadTop_End", "Alice_Head", smpl_at("head") + Vec3(0, 0.18, 0));
  for (const auto& [S, side] : {std::pair{"Left", "left"}, std::pair{"Right", "right"}}) {
    const std::string p = std::string("Alice_") + S, sd = side;
    r.add(p + "Clavicle", "Alice_Chest", smpl_at(sd + "_collar"), sd + "_collar");
    r.add(p + "UpperArm", p + "Clavicle", smpl_at(sd + "_shoulder"), sd + "_shoulder");
    r.add(p + "UpperArmTwist", p + "UpperArm",
          lerp(smpl_at(sd + "_shoulder"), smpl_at(sd + "_elbow"), 0.5));
    r.add(p + "ForeArm", p + "UpperArmTwist", smpl_at(sd + "_elbow"), sd + "_elbow");
    r.add(p + "ForeArmRoll", p + "ForeArm",
          lerp(smpl_at(sd + "_elbow"), smpl_at(sd + "_wrist"), 0.5));
    r.add(p + "Hand", p + "ForeArmRoll", smpl_at(sd + "_wrist"), sd + "_wrist");
    r.add(p + "UpLeg", "Alice_Hips", smpl_at(sd + "_hip"), sd + "_hip");
    r.add(p + "UpLegTwist", p + "UpLeg", lerp(smpl_at(sd + "_hip"), smpl_at(sd + "_knee"), 0.5));
    r.add(p + "Leg", p + "UpLegTwist", smpl_at(sd + "_knee"), sd + "_knee");
    r.add(p + "Foot", p + "Leg", smpl_at(sd + "_ankle"), sd + "_ankle");
    r.add(p + "ToeBase", p + "Foot", smpl_at(sd + "_foot"), sd + "_foot");
    r.add(p + "Toe_End", p + "ToeBase", smpl_at(sd + "_foot") + Vec3(0, 0, 0.06));
  }
  r.axes = blender_axes();
  r.finish();
  return r;
}

// A rig whose side names lie: the bones named Left are on the body's right.
TestRig lying_sides() {
  TestRig r = vroid();
  r.label = "lying_sides";
  for (auto& name : r.in.names) {
    if (name.find("_L_") != std::string::npos) name.replace(name.find("_L_"), 3, "_X_");
    if (name.find("_R_") != std::string::npos) name.replace(name.find("_R_"), 3, "_L_");
    if (name.find("_X_") != std::string::npos) name.replace(name.find("_X_"), 3, "_R_");
  }
  std::map<std::string, std::string> swapped;
  for (auto [joint, bone] : r.expect) {
    if (bone.find("_L_") != std::string::npos)
      bone.replace(bone.find("_L_"), 3, "_R_");
    else if (bone.find("_R_") != std::string::npos)
      bone.replace(bone.find("_R_"), 3, "_L_");
    swapped[joint] = bone;
  }
  r.expect = swapped;
  return r;
}

// A left-handed axis system: the Unreal rig with its X axis flipped (the names stay true to
// the character; in right-handed terms the body is mirrored, so the rest pose puts the bones
// named left on the body's right).
TestRig left_handed() {
  TestRig r = unreal(3);
  r.label = "left_handed";
  for (auto& p : r.in.rest_positions) p.x() = -p.x();
  std::map<std::string, std::string> swapped;
  for (auto [joint, bone] : r.expect) {
    const size_t n = bone.size();
    if (n > 2 && bone.compare(n - 2, 2, "_l") == 0)
      bone[n - 1] = 'r';
    else if (n > 2 && bone.compare(n - 2, 2, "_r") == 0)
      bone[n - 1] = 'l';
    swapped[joint] = bone;
  }
  r.expect = swapped;
  return r;
}

TestRig scaled_100x() {
  TestRig r = auto_rig_pro();
  r.label = "scaled_100x";
  for (auto& p : r.in.rest_positions) p *= 100.0;
  r.scale *= 100.0;
  return r;
}

std::vector<TestRig> all_rigs() {
  return {unreal(3),      unreal(5),     vroid(),       vroid(false), auto_rig_pro(),
          twist_chains(), lying_sides(), left_handed(), scaled_100x()};
}

RigSkeleton rig_skeleton(const SkeletonInput& in) {
  RigSkeleton rig;
  rig.names = in.names;
  rig.parents = in.parents;
  rig.rest_positions = in.rest_positions;
  rig.rest_orientations.assign(in.names.size(), Mat3::Identity());
  return rig;
}

// A real CMU take onto SMPL (skips without the shared data).
Clip cmu_take() {
  const char* env = std::getenv("DANCELM_SHARED_DATA");
  const std::string root = env ? env : std::string(DANCELM_SHARED_DATA);
  const std::string path = root + "/cmu/05_20_cgspeed-mb.bvh";
  if (!std::filesystem::exists(path)) return Clip{};
  Clip clip = read_bvh_clip(path);
  Clip cut = Clip::at_rest(std::min(clip.frames(), 240), clip.fps);
  for (int t = 0; t < cut.frames(); ++t) {
    cut.trans[t] = clip.trans[t];
    for (int j = 0; j < kSmplJointCount; ++j) cut.rotation(t, j) = clip.rotation(t, j);
  }
  return cut;
}

TEST(MappingEngine, EveryTestRigMapsEveryJointAsExpected) {
  for (const TestRig& rig : all_rigs()) {
    const SkeletonMap m = map_rig(rig.in, rig.label);
    EXPECT_EQ(m.method, "structure") << rig.label;
    EXPECT_TRUE(m.missing_required.empty()) << rig.label;
    for (int j = 0; j < kSmplJointCount; ++j) {
      const std::string& joint = smpl_skeleton().names[j];
      const auto want = rig.expect.count(joint) ? rig.expect.at(joint) : std::string();
      EXPECT_EQ(m.match.bones[j], want) << rig.label << " " << joint << ": " << m.reasons[j];
      if (!want.empty()) {
        EXPECT_GT(m.confidence[j], 0.0) << rig.label << " " << joint;
      }
    }
    if (rig.label == "unreal5") {
      EXPECT_EQ(m.match.chains[smpl_joint_index("spine2")], std::vector<std::string>{"spine_03"});
      EXPECT_EQ(m.match.chains[smpl_joint_index("spine3")], std::vector<std::string>{"spine_05"});
    }
    if (rig.label == "twist_chains") {  // twist bones inside a limb join its chain
      EXPECT_EQ(m.match.chains[smpl_joint_index("left_shoulder")],
                std::vector<std::string>{"Alice_LeftUpperArmTwist"});
      EXPECT_EQ(m.match.chain_modes[smpl_joint_index("left_shoulder")], "twist");
    }
    // The rest frame: the axes undo the rig's, the unit its scale.
    const Mat3 expected_axes = rig.axes.transpose();
    EXPECT_LT((m.frame.axis_conversion - expected_axes).norm(), 1e-9) << rig.label;
    EXPECT_DOUBLE_EQ(m.frame.unit_scale, 1.0 / rig.scale) << rig.label;
    EXPECT_EQ(m.frame.pose, "T-pose") << rig.label;
    EXPECT_NEAR(m.frame.axis_conversion.determinant(), 1.0, 1e-9) << rig.label;
  }
}

TEST(MappingEngine, SideNamesThatDisagreeWithTheRestPoseAreWarnedAbout) {
  for (const TestRig& rig : {lying_sides(), left_handed()}) {
    const SkeletonMap m = map_rig(rig.in, rig.label);
    ASSERT_FALSE(m.warnings.empty()) << rig.label;
    EXPECT_NE(m.warnings[0].find("side names disagree"), std::string::npos) << m.warnings[0];
    EXPECT_LT(m.confidence[smpl_joint_index("left_wrist")], 0.9) << rig.label;
  }
  EXPECT_TRUE(map_rig(vroid().in, "vroid").warnings.empty());
}

TEST(MappingEngine, RealTakeRetargetedOntoEachRigReadsBackInFkAndKeysComeBackExactly) {
  const Clip clip = cmu_take();
  if (clip.frames() == 0) GTEST_SKIP() << "shared data absent: cmu/05_20_cgspeed-mb.bvh";
  const Skeleton& smpl = smpl_skeleton();
  for (const TestRig& rig : all_rigs()) {
    const SkeletonMap m = map_rig(rig.in, rig.label);
    const Retarget retarget(rig_skeleton(rig.in), m.joint_map(), rig.label);
    const RigMotion keys = retarget.from_smpl(clip);
    const Clip back = retarget.to_smpl(keys);
    const RigMotion again = retarget.from_smpl(back);
    double worst_key = 0.0;
    for (size_t k = 0; k < keys.local_rotations.size(); ++k)
      worst_key = std::max(worst_key, (keys.local_rotations[k] - again.local_rotations[k]).norm());
    EXPECT_LT(worst_key, 1e-9) << rig.label;
    double worst_cos = 1.0;
    for (int t = 0; t < clip.frames(); ++t) {
      const WorldPose a = forward_kinematics(smpl, clip.trans[t], clip.local_matrices(t));
      const WorldPose b = forward_kinematics(smpl, back.trans[t], back.local_matrices(t));
      for (int j = 1; j < kSmplJointCount; ++j) {
        const int p = smpl.parents[j];
        if (m.match.bones[j].empty() || m.match.bones[p].empty()) continue;
        const Vec3 da = a.positions[j] - a.positions[p], db = b.positions[j] - b.positions[p];
        worst_cos = std::min(worst_cos, da.normalized().dot(db.normalized()));
      }
    }
    EXPECT_GE(worst_cos, 0.99) << rig.label;
  }
}

TEST(MappingEngine, NonHumanoidsAreRefusedNamingWhatIsMissing) {
  // A quadruped: four legs, a horizontal spine, a head in front.
  TestRig dog;
  dog.add("pelvis", "", Vec3(0, 0.5, -0.4));
  dog.add("spine", "pelvis", Vec3(0, 0.5, 0.0));
  dog.add("chest", "spine", Vec3(0, 0.5, 0.4));
  dog.add("neck", "chest", Vec3(0, 0.6, 0.5));
  dog.add("head", "neck", Vec3(0, 0.7, 0.6));
  for (const auto& [S, x] : {std::pair{"L", 0.1}, std::pair{"R", -0.1}}) {
    const std::string s = S;
    dog.add("thigh_" + s, "pelvis", Vec3(x, 0.45, -0.4));
    dog.add("shin_" + s, "thigh_" + s, Vec3(x, 0.25, -0.45));
    dog.add("foot_" + s, "shin_" + s, Vec3(x, 0.05, -0.4));
    dog.add("upperarm_" + s, "chest", Vec3(x, 0.45, 0.4));
    dog.add("forearm_" + s, "upperarm_" + s, Vec3(x, 0.25, 0.4));
    dog.add("hand_" + s, "forearm_" + s, Vec3(x, 0.05, 0.42));
    dog.add("toes_" + s, "foot_" + s, Vec3(x, 0.0, -0.35));
  }
  const SkeletonMap m = map_rig(dog.in, "dog");
  EXPECT_FALSE(m.missing_required.empty());
  bool says_quadruped = false;
  for (const auto& n : m.match.notes)
    says_quadruped |= n.find("not a humanoid") != std::string::npos;
  EXPECT_TRUE(says_quadruped);
  // A prop rig: a door and its hinge.
  TestRig door;
  door.add("Bone", "", Vec3(0, 0, 0));
  door.add("hinge", "Bone", Vec3(0, 1, 0));
  door.add("door", "hinge", Vec3(1, 1, 0));
  const SkeletonMap p = map_rig(door.in, "door");
  EXPECT_EQ(p.method, "");
  EXPECT_EQ(p.missing_required.size(), required_smpl_joints().size());
  bool names_hands = false;
  for (const auto& n : p.match.notes) names_hands |= n.find("no left hand") != std::string::npos;
  EXPECT_TRUE(names_hands);
}

TEST(MappingEngine, AnUpperBodyRigGetsNoLegsAndSaysSo) {
  TestRig r = vroid();
  TestRig upper;
  for (int k = 0; k < r.in.size(); ++k) {
    const std::string& n = r.in.names[k];
    if (n.find("Leg") != std::string::npos || n.find("Foot") != std::string::npos ||
        n.find("Toe") != std::string::npos)
      continue;
    upper.add(n, r.in.parents[k] >= 0 ? r.in.names[r.in.parents[k]] : "", r.in.rest_positions[k]);
  }
  const SkeletonMap m = map_rig(upper.in, "upper");
  EXPECT_EQ(m.method, "structure");
  EXPECT_TRUE(m.upper_body_only);
  EXPECT_TRUE(m.missing_required.empty());
  EXPECT_EQ(m.match.bones[smpl_joint_index("pelvis")], "J_Bip_C_Hips");
  EXPECT_EQ(m.match.bones[smpl_joint_index("left_shoulder")], "J_Bip_L_UpperArm");
  EXPECT_EQ(m.match.bones[smpl_joint_index("left_hip")], "");
}

TEST(MappingEngine, NamesAreReadAsTheRulesSay) {
  const auto side = [](const std::string& n) { return analyse_bone_name(n).side; };
  const auto part = [](const std::string& n) {
    return std::string(body_part_name(analyse_bone_name(n).part));
  };
  for (const char* n : {"LeftArm", "mixamorig:LeftArm", "arm.L", "Arm_L", "l_arm", "lShldr",
                        "J_Bip_L_UpperArm", "lhumerus", "upperarm_l", "Left Arm", "leftarm"})
    EXPECT_EQ(side(n), Side::kLeft) << n;
  EXPECT_EQ(side("RightForeArm"), Side::kRight);
  EXPECT_EQ(side("rradius"), Side::kRight);
  EXPECT_EQ(side("lowerback"), Side::kNone);
  EXPECT_EQ(side("root"), Side::kNone);
  EXPECT_EQ(part("LeftUpLeg"), "thigh");
  EXPECT_EQ(part("UpperLeg_L"), "thigh");
  EXPECT_EQ(part("lfemur"), "thigh");
  EXPECT_EQ(part("LeftHip"), "thigh");
  EXPECT_EQ(part("Hips"), "hips");
  EXPECT_EQ(part("calf_l"), "shin");
  EXPECT_EQ(part("LeftLeg"), "shin");
  EXPECT_EQ(part("LowerArm_L"), "forearm");
  EXPECT_EQ(part("LeftHandMiddle1"), "finger");
  EXPECT_EQ(part("Shoulder_L"), "shoulder");
  EXPECT_EQ(part("clavicle_l"), "collar");
  EXPECT_EQ(part("J_Bip_C_UpperChest"), "spine");
  EXPECT_EQ(part("abdomenLower"), "spine");
  EXPECT_TRUE(analyse_bone_name("upperarm_twist_01_l").twist);
  EXPECT_TRUE(analyse_bone_name("HeadTop_End").helper);
  EXPECT_TRUE(analyse_bone_name("ik_foot_l").helper);
  EXPECT_FALSE(analyse_bone_name("LeftFoot").helper);
}

TEST(MappingEngine, BadSkeletonsAreClearErrors) {
  SkeletonInput in;
  in.names = {"a", "b"};
  in.parents = {1, 0};
  in.rest_positions = {Vec3::Zero(), Vec3::UnitY()};
  try {
    map_rig(in, "cyclic");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cycle"), std::string::npos) << e.what();
  }
  in.parents = {-1, 5};
  EXPECT_THROW(map_rig(in, "out of range"), Error);
  // Two trees: the arms apart from the head (no chest joins them) is a refusal, not a map.
  {
    TestRig apart = vroid();
    for (size_t k = 0; k < apart.in.names.size(); ++k)
      if (apart.in.names[k] == "J_Bip_L_Shoulder") apart.in.parents[k] = -1;
    const SkeletonMap m = map_rig(apart.in, "apart");
    EXPECT_EQ(m.method, "");
    EXPECT_FALSE(m.missing_required.empty());
  }
  in.parents = {-1, 0};
  in.names = {"a", "a"};
  EXPECT_THROW(map_rig(in, "repeated"), Error);
}

}  // namespace
}  // namespace dancelm
