// A parsed BVH onto a Clip: the engine's map of its skeleton, through the one retargeting
// mechanism (retarget.h) that also serves Blender rigs.
#include "bvh/bvh_clip.h"

#include <cmath>

#include "base/error.h"
#include "mapping/map_json.h"

namespace dancelm {

namespace {

SkeletonMap convention_map(const Bvh& bvh, const BvhConvention& convention) {
  check_bvh_convention(convention, bvh.skeleton, bvh.source);
  SkeletonMap m;
  m.method = "convention";
  m.profile = convention.name;
  m.match.profile = convention.name;
  m.match.bones = convention.smpl_to_bvh;
  m.has_rest_frame = true;
  m.frame.axis_conversion = convention.axis_conversion;
  const BvhUnit& unit = bvh_unit(convention, bvh);
  m.frame.unit_scale = unit.metres_per_unit;
  m.frame.unit_label = unit.label;
  m.frame.facing_from = "convention";
  for (int j = 0; j < kSmplJointCount; ++j)
    if (!m.match.bones[j].empty()) {
      m.confidence[j] = 1.0;
      m.reasons[j] = "convention " + convention.name + ": joint name '" + m.match.bones[j] + "'";
    }
  return m;
}

}  // namespace

SkeletonMap bvh_skeleton_map(const Bvh& bvh, const BvhClipOptions& options) {
  if (!options.convention.empty() && !options.map_file.empty())
    throw Error(bvh.source + ": give a convention or a map file, not both");
  if (!options.convention.empty()) return convention_map(bvh, bvh_convention(options.convention));
  if (!options.map_file.empty()) {
    SkeletonMap m = read_rig_map(options.map_file, &bvh.skeleton.names);
    if (!m.has_rest_frame) {
      const RestFrame measured =
          rest_frame_of(skeleton_input(bvh.skeleton), m.match.bones, options.map_file);
      m.frame = measured;
      m.has_rest_frame = true;
    }
    return m;
  }
  return map_bvh(bvh.skeleton, bvh.source);
}

Retarget bvh_retarget(const Bvh& bvh, const SkeletonMap& map) {
  return Retarget(rig_from_skeleton(bvh.skeleton), map.joint_map(), bvh.source);
}

Retarget bvh_retarget(const Bvh& bvh, const BvhConvention& convention) {
  return bvh_retarget(bvh, convention_map(bvh, convention));
}

RigMotion bvh_rig_motion(const Bvh& bvh, double fps) {
  RigMotion motion;
  motion.fps = fps;
  motion.root_positions.resize(bvh.frames);
  for (int t = 0; t < bvh.frames; ++t) motion.root_positions[t] = bvh.root_position(t);
  // Non-root position channels (rare) are not part of a rig's motion; rotations are.
  motion.local_rotations = bvh.rotations;
  return motion;
}

Clip bvh_to_clip(const Bvh& bvh, const BvhClipOptions& options) {
  if (options.fps != 0.0 && !(options.fps > 0.0 && std::isfinite(options.fps)))
    throw Error(bvh.source + ": the frame rate override must be positive, got " +
                std::to_string(options.fps));
  const SkeletonMap map = bvh_skeleton_map(bvh, options);
  if (bvh.frames == 0) throw Error(bvh.source + ": the file has no frames");
  const double fps = options.fps > 0.0 ? options.fps : bvh.fps();
  Clip clip = bvh_retarget(bvh, map).to_smpl(bvh_rig_motion(bvh, fps));
  // Finite input can still overflow (offsets of 1e300): never hand on an inf or NaN.
  validate_clip(clip, bvh.source);
  return clip;
}

Clip read_bvh_clip(const std::string& path, double fps_override, const std::string& map_file) {
  BvhClipOptions options;
  options.fps = fps_override;
  options.map_file = map_file;
  return bvh_to_clip(read_bvh(path), options);
}

}  // namespace dancelm
