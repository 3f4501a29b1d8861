// A parsed BVH onto a Clip: its convention's joint map, unit and axes, through the one
// retargeting mechanism (retarget.h) that also serves Blender rigs.
#include <cmath>

#include "bvh_clip.h"
#include "error.h"

namespace dancelm {

Retarget bvh_retarget(const Bvh& bvh, const BvhConvention& convention) {
  check_bvh_convention(convention, bvh.skeleton, bvh.source);
  SmplJointMap map;
  map.rig_joints = convention.smpl_to_bvh;
  map.axis_conversion = convention.axis_conversion;
  map.unit_scale = bvh_unit(convention, bvh).metres_per_unit;
  return Retarget(rig_from_skeleton(bvh.skeleton), map, bvh.source);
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
  const BvhConvention& convention = options.convention.empty()
                                        ? detect_bvh_convention(bvh.skeleton, bvh.source)
                                        : bvh_convention(options.convention);
  if (bvh.frames == 0) throw Error(bvh.source + ": the file has no frames");
  const double fps = options.fps > 0.0 ? options.fps : bvh.fps();
  Clip clip = bvh_retarget(bvh, convention).to_smpl(bvh_rig_motion(bvh, fps));
  // Finite input can still overflow (offsets of 1e300): never hand on an inf or NaN.
  validate_clip(clip, bvh.source);
  return clip;
}

Clip read_bvh_clip(const std::string& path, double fps_override) {
  BvhClipOptions options;
  options.fps = fps_override;
  return bvh_to_clip(read_bvh(path), options);
}

}  // namespace dancelm
