// The mapping engine's one entry for rigs and one for BVH skeletons (see skeleton_map.h).
#include "mapping/skeleton_map.h"

#include <algorithm>
#include <cstdio>

#include "base/error.h"

namespace dancelm {
namespace {

std::vector<std::string> missing_required(const std::vector<std::string>& bones, bool upper_body) {
  std::vector<std::string> missing;
  for (const auto& j : required_smpl_joints()) {
    if (upper_body && is_leg_joint(j)) continue;
    if (bones[smpl_joint_index(j)].empty()) missing.push_back(j);
  }
  return missing;
}

std::string join(const std::vector<std::string>& items, const std::string& sep = "; ") {
  std::string out;
  for (size_t k = 0; k < items.size(); ++k) out += (k ? sep : "") + items[k];
  return out;
}

SkeletonMap from_profile(const ProfileMatch& match, const std::string& method,
                         const std::string& evidence) {
  SkeletonMap m;
  m.match = match;
  m.method = match.profile.empty() ? "" : method;
  m.profile = match.profile;
  for (int j = 0; j < kSmplJointCount; ++j) {
    if (match.bones[j].empty()) continue;
    m.confidence[j] = 1.0;
    m.reasons[j] = evidence + " " + match.profile + ": joint name '" + match.bones[j] + "'";
  }
  m.missing_required = missing_required(match.bones, false);
  return m;
}

std::string frame_summary(const RestFrame& f) {
  char scale[64];
  std::snprintf(scale, sizeof scale, "%g", f.unit_scale);
  return "facing from the " + f.facing_from + ", " + f.pose + ", unit " + f.unit_label + " (" +
         scale + " m)";
}

SkeletonMap from_structure(const StructureMap& s) {
  SkeletonMap m;
  m.method = "structure";
  m.match = s.match;
  m.confidence = s.confidence;
  m.reasons = s.reasons;
  m.warnings = s.warnings;
  m.has_rest_frame = true;
  m.frame = s.frame;
  m.upper_body_only = s.upper_body_only;
  m.missing_required = missing_required(s.match.bones, s.upper_body_only);
  return m;
}

}  // namespace

SmplJointMap SkeletonMap::joint_map() const {
  SmplJointMap map;
  map.rig_joints = match.bones;
  map.position_joints = match.positions;
  map.chains = match.chains;
  for (int j = 0; j < kSmplJointCount; ++j)
    map.chain_modes[j] = match.chain_modes[j] == "bend" ? ChainMode::kBend : ChainMode::kTwist;
  if (has_rest_frame) {
    map.axis_conversion = frame.axis_conversion;
    map.unit_scale = frame.unit_scale;
  }
  map.parent_overrides = match.follows;
  return map;
}

SkeletonInput skeleton_input(const Skeleton& skeleton) {
  SkeletonInput in;
  in.names = skeleton.names;
  in.parents = skeleton.parents;
  in.rest_positions = skeleton.rest_positions();
  return in;
}

SkeletonMap map_rig(const SkeletonInput& skeleton, const std::string& what) {
  const bool has_rest = !skeleton.rest_positions.empty();
  if (has_rest) skeleton.validate(what);
  const ProfileMatch profile = detect_profile(skeleton.names);
  SkeletonMap by_profile = from_profile(profile, "preset", "preset");
  if (!has_rest || by_profile.missing_required.empty()) return by_profile;
  const StructureMap structure = map_by_structure(skeleton, what);
  // A map by structure must have every required joint (a rig whose legs and arms branch at
  // one joint has no chest, spine3).
  bool better = structure.ok && from_structure(structure).missing_required.empty();
  if (better) {
    // The structure wins only where it maps a required joint the profile lacks.
    better = false;
    for (const auto& j : by_profile.missing_required)
      better = better || !structure.match.bones[smpl_joint_index(j)].empty();
  }
  if (!better) {
    if (!structure.ok)
      by_profile.match.notes.push_back("not mapped by hierarchy either: " +
                                       join(structure.problems));
    else if (!from_structure(structure).missing_required.empty())
      by_profile.match.notes.push_back(
          "not mapped by hierarchy either: required joints not found: " +
          join(from_structure(structure).missing_required, ", "));
    return by_profile;
  }
  SkeletonMap m = from_structure(structure);
  m.match.notes.push_back(
      (profile.profile.empty() ? std::string("no preset matches these bone names")
                               : "no preset maps this rig fully (closest: " + profile.profile +
                                     ", " + std::to_string(profile.count()) + " joints)") +
      "; mapped by its hierarchy and rest pose (" + frame_summary(m.frame) + ")");
  for (const auto& w : m.warnings) m.match.notes.push_back(w);
  if (m.match.count() < kSmplJointCount)
    m.match.notes.push_back(missing_joints_note(m.match.missing()));
  return m;
}

SkeletonMap map_bvh(const Skeleton& skeleton, const std::string& what) {
  if (const BvhConvention* c = find_bvh_convention(skeleton)) {
    ProfileMatch match;
    match.profile = c->name;
    match.bones = c->smpl_to_bvh;
    SkeletonMap m = from_profile(match, "convention", "convention");
    m.has_rest_frame = true;
    m.frame.axis_conversion = c->axis_conversion;
    const BvhUnit& unit = convention_unit(*c, skeleton, what);
    m.frame.unit_scale = unit.metres_per_unit;
    m.frame.unit_label = unit.label;
    m.frame.facing_from = "convention";
    return m;
  }
  const SkeletonInput input = skeleton_input(skeleton);
  const StructureMap structure = map_by_structure(input, what);
  std::vector<std::string> problems = structure.problems;
  if (structure.ok) {
    SkeletonMap m = from_structure(structure);
    if (m.missing_required.empty()) return m;
    problems.push_back("required joints not found: " + join(m.missing_required, ", "));
  }
  throw Error(what + ": unknown BVH skeleton (joints found: " +
              join_joint_names(skeleton.names, 40) + "); no known convention matches" +
              bvh_conventions_lacking(skeleton) + "; not a humanoid the engine can map by its " +
              "hierarchy: " + join(problems) + " (give the joints with --map FILE.json)");
}

}  // namespace dancelm
