// The mapping engine: one place that maps a skeleton (joint names, parents, rest positions)
// onto the SMPL joints the model uses, for Blender rigs (the add-on's core/mapping.detect) and
// BVH files (bvh/bvh_clip.h) alike.
//
// Order of the evidence:
// 1. profiles (rig_profiles.h): a rig-family profile that maps every required joint by its
//    names is used as it is (what the presets always did: same bones, chains, places, rig
//    settings); a BVH whose joint names are all those of a known convention
//    (skeleton_conventions.h) is read by that convention, with its units and axes;
// 2. structure (skeleton_structure.h): otherwise the hierarchy and rest pose map it, names only
//    proposing the hands, feet and head; each joint gets a confidence and a reason;
// 3. a skeleton neither maps is refused with the list of what is missing (a quadruped, a prop
//    rig), never mapped silently; a rig given by names alone keeps the best partial profile.
#pragma once
#include <string>
#include <vector>

#include "mapping/rig_profiles.h"
#include "mapping/skeleton_conventions.h"
#include "mapping/skeleton_structure.h"
#include "motion/retarget.h"
#include "motion/skeleton.h"

namespace dancelm {

struct SkeletonMap {
  std::string method;   // "preset", "convention", "structure" or "" (nothing mapped)
  std::string profile;  // the preset's or convention's name ("" for structure)
  ProfileMatch match;   // bones, chains, places, settings, follows, root motion, notes
  std::vector<double> confidence = std::vector<double>(kSmplJointCount, 0.0);
  std::vector<std::string> reasons = std::vector<std::string>(kSmplJointCount);
  std::vector<std::string> warnings;
  std::vector<std::string> missing_required;  // required SMPL joints not mapped
  bool has_rest_frame = false;  // frame below was measured (structure) or known (convention)
  RestFrame frame;
  bool upper_body_only = false;

  // The joint map the Retarget takes (axes and unit from the frame when it has one).
  SmplJointMap joint_map() const;
};

// A rig (the add-on): profiles by names, then structure when rest positions are given
// (skeleton.rest_positions empty: names only).
SkeletonMap map_rig(const SkeletonInput& skeleton, const std::string& what);

// A BVH skeleton: a convention by exact names, else structure; throws dancelm::Error naming
// `what`, the joints found, what each convention lacks and why the structure does not map.
SkeletonMap map_bvh(const Skeleton& skeleton, const std::string& what);

// The input of a BVH skeleton (rest positions from its offsets).
SkeletonInput skeleton_input(const Skeleton& skeleton);

}  // namespace dancelm
