// BVH motion files: a native reader for any hierarchy (per-joint channel count and order,
// End Sites, CRLF, tabs, scientific notation). The reader keeps the file's own skeleton and
// units; bvh_conventions.h and bvh_clip.h map it onto SMPL. bvh_writer.h writes Clips.
#pragma once
#include <string>
#include <vector>

#include "motion/rotation.h"
#include "motion/skeleton.h"

namespace dancelm {

enum class BvhChannel { Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation };

struct Bvh {
  std::string source;  // file path (or a label), used in error messages
  Skeleton skeleton;   // names, parents, rest offsets in the file's units
  std::vector<std::vector<BvhChannel>> channels;  // per joint, in the file's order
  std::vector<std::vector<Vec3>> end_sites;       // per joint: offsets of its End Sites
  double frame_time = 0.0;                        // seconds per frame, as the file states
  int frames = 0;
  // Per frame and joint (frame-major, [t * joints + j]): the joint's translation from its
  // parent (its offset, plus its position channels where it has any; for the root this is
  // its world position) and its local rotation (the rotation channels applied in the order
  // they are listed).
  std::vector<Vec3> translations;
  std::vector<Mat3> rotations;

  int joints() const { return skeleton.size(); }
  double fps() const { return 1.0 / frame_time; }
  Vec3 root_position(int frame) const {
    return translations[static_cast<size_t>(frame) * joints()];
  }
  const Mat3& rotation(int frame, int joint) const {
    return rotations[static_cast<size_t>(frame) * joints() + joint];
  }
  const Vec3& translation(int frame, int joint) const {
    return translations[static_cast<size_t>(frame) * joints() + joint];
  }
};

// Parses BVH text. `source` names the file in error messages. Throws dancelm::Error naming
// the source, the line and what was expected for truncated or malformed input, absurd
// counts, and NaN or infinite values.
Bvh parse_bvh(const std::string& text, const std::string& source);
// Reads and parses a file; an unreadable file is a dancelm::Error naming it.
Bvh read_bvh(const std::string& path);

// The file's own forward kinematics at one frame (world positions and orientations of its
// joints, in its units), used to check mappings against the source.
WorldPose bvh_world_pose(const Bvh& bvh, int frame);

}  // namespace dancelm
