// The BVH conventions we map onto SMPL, and their detection by joint names.
//
// How the maps were chosen (from the files in ../shared/data/cmu and cmu_general): all
// four CMU conventions are Y up, the body faces +Z at rest (toe End Sites point +Z) and
// its left is +X, as in SMPL, so their axis conversion is the identity. A BVH joint's
// rotation moves the bones to its children, so each SMPL joint is driven by the BVH joint
// whose rotation moves the same bone: where a file puts zero-length joints in a chain
// (cgspeed's LHipJoint, LowerBack, Neck, LeftShoulder, lhand...; the ASF names' lhipjoint,
// lowerback, lowerneck, lclavicle, lhand), the SMPL joint is given the zero-length joint
// that turns the next bone. Spine chains differ in length; their ends are matched (the
// pelvis, the chest, the neck, the head) and what lies between is shared out.
//
// cgspeed's chest joint (Spine1 / Chest2 / thorax) carries three zero-length joints: the
// lower neck (Neck / lowerneck) and the two collars. SMPL's spine3 turns both its neck bone
// and its collars, so it can follow only one of them: it follows the lower neck, so SMPL's
// spine3->neck bone points along the file's lower neck (the collars and arms keep their own
// world rotations; only the collar joints' positions swing with the lower neck's bend, a
// few centimetres). The lower-back joint at the hips (LowerBack / lowerback) turns the
// first spine bone, so it drives SMPL's spine1, and the wrist is the zero-length joint
// that turns the hand (LeftFingerBase / lhand).
#include "mapping/skeleton_conventions.h"

#include <cmath>
#include <utility>

#include "base/error.h"

namespace dancelm {
namespace {

std::vector<std::string> smpl_map(const std::vector<std::pair<const char*, const char*>>& pairs) {
  std::vector<std::string> map(kSmplJointCount);
  for (const auto& [smpl, bvh] : pairs) map[smpl_joint_index(smpl)] = bvh;
  return map;
}

// CMU's cgspeed conversions are in the units of the CMU ASF files: 1/0.45 inch.
constexpr double kCmuUnit = 0.0254 / 0.45;

std::vector<BvhConvention> make_conventions() {
  std::vector<BvhConvention> all;

  // cgspeed MotionBuilder-friendly, 31 joints (e.g. 05_20_cgspeed-mb.bvh).
  all.push_back({"cgspeed_mb31",
                 "CMU cgspeed MotionBuilder-friendly BVH, 31 joints (Hips, LeftUpLeg, LowerBack, "
                 "Spine1, Neck1, LeftArm...)",
                 smpl_map({{"pelvis", "Hips"},
                           {"left_hip", "LeftUpLeg"},
                           {"right_hip", "RightUpLeg"},
                           {"left_knee", "LeftLeg"},
                           {"right_knee", "RightLeg"},
                           {"left_ankle", "LeftFoot"},
                           {"right_ankle", "RightFoot"},
                           {"left_foot", "LeftToeBase"},
                           {"right_foot", "RightToeBase"},
                           {"spine1", "LowerBack"},
                           {"spine2", "Spine"},
                           {"spine3", "Neck"},
                           {"neck", "Neck1"},
                           {"head", "Head"},
                           {"left_collar", "LeftShoulder"},
                           {"right_collar", "RightShoulder"},
                           {"left_shoulder", "LeftArm"},
                           {"right_shoulder", "RightArm"},
                           {"left_elbow", "LeftForeArm"},
                           {"right_elbow", "RightForeArm"},
                           {"left_wrist", "LeftFingerBase"},
                           {"right_wrist", "RightFingerBase"},
                           {"left_hand", "LeftHandIndex1"},
                           {"right_hand", "RightHandIndex1"}}),
                 {{"CMU units (1/0.45 inch)", kCmuUnit}},
                 Mat3::Identity()});

  // cgspeed 3dsMax-friendly, 31 joints (e.g. 94_01_cgspeed-max.bvh, 131_01.bvh); arms
  // hang down at rest.
  all.push_back({"cgspeed_max31",
                 "CMU cgspeed 3dsMax-friendly BVH, 31 joints (Hips, LeftHip, lowerback, Chest2, "
                 "lowerneck, LeftCollar...)",
                 smpl_map({{"pelvis", "Hips"},
                           {"left_hip", "LeftHip"},
                           {"right_hip", "RightHip"},
                           {"left_knee", "LeftKnee"},
                           {"right_knee", "RightKnee"},
                           {"left_ankle", "LeftAnkle"},
                           {"right_ankle", "RightAnkle"},
                           {"left_foot", "LeftToe"},
                           {"right_foot", "RightToe"},
                           {"spine1", "lowerback"},
                           {"spine2", "Chest"},
                           {"spine3", "lowerneck"},
                           {"neck", "Neck"},
                           {"head", "Head"},
                           {"left_collar", "LeftCollar"},
                           {"right_collar", "RightCollar"},
                           {"left_shoulder", "LeftShoulder"},
                           {"right_shoulder", "RightShoulder"},
                           {"left_elbow", "LeftElbow"},
                           {"right_elbow", "RightElbow"},
                           {"left_wrist", "lhand"},
                           {"right_wrist", "rhand"},
                           {"left_hand", "LFingers"},
                           {"right_hand", "RFingers"}}),
                 {{"CMU units (1/0.45 inch)", kCmuUnit}},
                 Mat3::Identity()});

  // CMU's own ASF joint names, 31 joints (e.g. cmu_general/16_01.bvh): the same hierarchy,
  // rest offsets and units as cgspeed's MotionBuilder files (an ASF bone's name is the
  // joint that turns it, so lfemur sits at the hip and turns the thigh), T-pose arms.
  all.push_back({"cmu_asf31",
                 "CMU ASF-named BVH, 31 joints (hip, lhipjoint, lfemur, ltibia, lfoot, lowerback, "
                 "upperback, thorax, "
                 "lowerneck, upperneck, lclavicle, lhumerus, lradius, lwrist...)",
                 smpl_map({{"pelvis", "hip"},
                           {"left_hip", "lfemur"},
                           {"right_hip", "rfemur"},
                           {"left_knee", "ltibia"},
                           {"right_knee", "rtibia"},
                           {"left_ankle", "lfoot"},
                           {"right_ankle", "rfoot"},
                           {"left_foot", "ltoes"},
                           {"right_foot", "rtoes"},
                           {"spine1", "lowerback"},
                           {"spine2", "upperback"},
                           {"spine3", "lowerneck"},
                           {"neck", "upperneck"},
                           {"head", "head"},
                           {"left_collar", "lclavicle"},
                           {"right_collar", "rclavicle"},
                           {"left_shoulder", "lhumerus"},
                           {"right_shoulder", "rhumerus"},
                           {"left_elbow", "lradius"},
                           {"right_elbow", "rradius"},
                           {"left_wrist", "lhand"},
                           {"right_wrist", "rhand"},
                           {"left_hand", "lfingers"},
                           {"right_hand", "rfingers"}}),
                 {{"CMU units (1/0.45 inch)", kCmuUnit}},
                 Mat3::Identity()});

  // Daz/SecondLife, 43 joints (e.g. 60_01_scaled.bvh, 05_20_cgspeed-daz.bvh). One spine
  // joint fewer than SMPL: abdomen drives spine1, chest drives spine3 (it carries the
  // collars and the neck), spine2 stays at rest. No toe joint: SMPL's feet stay at rest.
  // Units: cgspeed's Daz files are in centimetres; the salsa "scaled" files hold exactly
  // the same skeleton divided by 128 (hip height 0.66 instead of 0.85), so their metres
  // per unit are 1.28 (the leg then measures 0.82 m against SMPL's 0.82 m).
  all.push_back({"daz43",
                 "Daz/SecondLife BVH, 43 joints (hip, abdomen, chest, neck, head, lCollar, lShldr, "
                 "lForeArm, lHand, "
                 "lButtock, lThigh, lShin, lFoot, fingers)",
                 smpl_map({{"pelvis", "hip"},
                           {"left_hip", "lThigh"},
                           {"right_hip", "rThigh"},
                           {"left_knee", "lShin"},
                           {"right_knee", "rShin"},
                           {"left_ankle", "lFoot"},
                           {"right_ankle", "rFoot"},
                           {"spine1", "abdomen"},
                           {"spine3", "chest"},
                           {"neck", "neck"},
                           {"head", "head"},
                           {"left_collar", "lCollar"},
                           {"right_collar", "rCollar"},
                           {"left_shoulder", "lShldr"},
                           {"right_shoulder", "rShldr"},
                           {"left_elbow", "lForeArm"},
                           {"right_elbow", "rForeArm"},
                           {"left_wrist", "lHand"},
                           {"right_wrist", "rHand"},
                           {"left_hand", "lMid1"},
                           {"right_hand", "rMid1"}}),
                 {{"centimetres", 0.01},
                  {"metres", 1.0},
                  {"centimetres / 128 (CMU salsa 'scaled' files)", 1.28}},
                 Mat3::Identity()});

  // SMPL names, as write_bvh writes them: every joint maps to itself.
  std::vector<std::pair<const char*, const char*>> identity;
  for (const auto& name : smpl_skeleton().names) identity.emplace_back(name.c_str(), name.c_str());
  all.push_back({"smpl",
                 "SMPL-named BVH, 24 joints (pelvis, left_hip, ... as dancelm writes them)",
                 smpl_map(identity),
                 {{"metres", 1.0}, {"centimetres", 0.01}},
                 Mat3::Identity()});
  return all;
}

std::vector<std::string> missing_joints(const BvhConvention& convention, const Skeleton& skeleton) {
  std::vector<std::string> missing;
  for (const auto& name : convention.smpl_to_bvh)
    if (!name.empty() && skeleton.find(name) < 0) missing.push_back(name);
  return missing;
}

}  // namespace

std::string join_joint_names(const std::vector<std::string>& names, size_t limit) {
  std::string out;
  for (size_t n = 0; n < names.size() && n < limit; ++n) out += (n ? ", " : "") + names[n];
  if (names.size() > limit) out += ", ... (" + std::to_string(names.size()) + " in all)";
  return out;
}

namespace {
std::string join(const std::vector<std::string>& names, size_t limit) {
  return join_joint_names(names, limit);
}
}  // namespace

const std::vector<BvhConvention>& bvh_conventions() {
  static const std::vector<BvhConvention> all = make_conventions();
  return all;
}

const BvhConvention& bvh_convention(const std::string& name) {
  std::vector<std::string> names;
  for (const auto& c : bvh_conventions()) {
    if (c.name == name) return c;
    names.push_back(c.name);
  }
  throw Error("unknown BVH convention '" + name + "' (known: " + join(names, 100) + ")");
}

void check_bvh_convention(const BvhConvention& convention, const Skeleton& skeleton,
                          const std::string& what) {
  const auto missing = missing_joints(convention, skeleton);
  if (!missing.empty())
    throw Error(what + ": the skeleton is not of convention '" + convention.name + "': it lacks " +
                join(missing, 10));
}

const BvhConvention* find_bvh_convention(const Skeleton& skeleton) {
  const BvhConvention* best = nullptr;
  size_t best_mapped = 0;
  for (const auto& c : bvh_conventions()) {
    size_t mapped = 0;
    for (const auto& name : c.smpl_to_bvh) mapped += name.empty() ? 0 : 1;
    if (missing_joints(c, skeleton).empty() && mapped > best_mapped) {
      best = &c;
      best_mapped = mapped;
    }
  }
  return best;
}

std::string bvh_conventions_lacking(const Skeleton& skeleton) {
  std::string needs;
  for (const auto& c : bvh_conventions())
    needs += "; " + c.name + " lacks " + join(missing_joints(c, skeleton), 4);
  return needs;
}

const BvhConvention& detect_bvh_convention(const Skeleton& skeleton, const std::string& what) {
  if (const BvhConvention* best = find_bvh_convention(skeleton)) return *best;
  throw Error(what + ": unknown BVH skeleton (joints found: " + join(skeleton.names, 40) +
              "); no known convention matches" + bvh_conventions_lacking(skeleton));
}

const BvhUnit& convention_unit(const BvhConvention& convention, const Skeleton& skeleton,
                               const std::string& what) {
  const auto rest = skeleton.rest_positions();
  auto position = [&](const char* smpl_name) {
    return rest[skeleton.index(convention.smpl_to_bvh[smpl_joint_index(smpl_name)], what)];
  };
  const double leg = (position("left_knee") - position("left_hip")).norm() +
                     (position("left_ankle") - position("left_knee")).norm();
  const auto smpl_rest = smpl_skeleton().rest_positions();
  const double smpl_leg =
      (smpl_rest[smpl_joint_index("left_knee")] - smpl_rest[smpl_joint_index("left_hip")]).norm() +
      (smpl_rest[smpl_joint_index("left_ankle")] - smpl_rest[smpl_joint_index("left_knee")]).norm();
  if (!(leg > 0.0))
    throw Error(what + ": the left leg has no length at rest; cannot tell the unit");
  const BvhUnit* best = &convention.units.front();
  for (const auto& unit : convention.units)
    if (std::abs(std::log(leg * unit.metres_per_unit / smpl_leg)) <
        std::abs(std::log(leg * best->metres_per_unit / smpl_leg)))
      best = &unit;
  return *best;
}

}  // namespace dancelm
