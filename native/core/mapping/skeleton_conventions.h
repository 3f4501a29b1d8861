// BVH skeleton conventions (joint names, units, axes), the mapping engine's profiles of the
// BVH files it has met; bvh/bvh_clip.h maps a parsed BVH onto a Clip with them, or with the
// engine's structural map (skeleton_map.h) when no convention's names are all there. Conventions
// known: the three of the CMU dance takes in ../shared/data/cmu (cgspeed MotionBuilder 31-joint,
// cgspeed 3dsMax 31-joint, Daz/SecondLife 43-joint), the joint names of CMU's own ASF files (31
// joints, e.g. cmu_general/16_01.bvh) and SMPL-named files (what write_bvh writes). A file's
// convention is detected from its joint names; the unit is chosen per file among the convention's
// known units by leg length.
#pragma once
#include <string>
#include <vector>

#include "motion/rotation.h"
#include "motion/skeleton.h"

namespace dancelm {

struct BvhUnit {
  std::string label;  // e.g. "centimetres"
  double metres_per_unit;
};

struct BvhConvention {
  std::string name;         // e.g. "cgspeed_mb31"
  std::string description;  // one line, for messages and bvh_info
  // For each SMPL joint (SMPL order) the name of the joint that drives it, or "".
  std::vector<std::string> smpl_to_bvh;
  // The units files of this convention come in; the one that makes the leg (hip to knee to
  // ankle) closest to SMPL's in length is used.
  std::vector<BvhUnit> units;
  Mat3 axis_conversion = Mat3::Identity();  // file axes -> SMPL axes
};

const std::vector<BvhConvention>& bvh_conventions();
// Throws dancelm::Error listing the known names when `name` is unknown.
const BvhConvention& bvh_convention(const std::string& name);
// The convention whose mapped joint names all appear in the skeleton (the one mapping the
// most joints, when several do), or nullptr.
const BvhConvention* find_bvh_convention(const Skeleton& skeleton);
// The convention whose mapped joint names all appear in the skeleton (the one mapping the
// most joints, when several do). Throws dancelm::Error naming `what`, listing the joints
// found and what each convention needs, when none matches.
const BvhConvention& detect_bvh_convention(const Skeleton& skeleton, const std::string& what);
// "a, b, c, ... (N in all)": the first `limit` names, for messages.
std::string join_joint_names(const std::vector<std::string>& names, size_t limit);
// "; cgspeed_mb31 lacks Hips, ..." for every convention: what each needs that is not there.
std::string bvh_conventions_lacking(const Skeleton& skeleton);
// Throws dancelm::Error when the skeleton lacks a joint the convention maps.
void check_bvh_convention(const BvhConvention& convention, const Skeleton& skeleton,
                          const std::string& what);

// The unit of a skeleton of this convention among the convention's, judged by leg length
// against SMPL's. `what` names the skeleton in the error for a leg of no length.
const BvhUnit& convention_unit(const BvhConvention& convention, const Skeleton& skeleton,
                               const std::string& what);

}  // namespace dancelm
