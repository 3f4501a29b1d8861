// A parsed BVH onto a Clip: its convention's joint map, unit and axes (bvh_conventions.h),
// through the one retargeting mechanism (retarget.h) that also serves Blender rigs.
#pragma once
#include <string>

#include "bvh_conventions.h"
#include "bvh_reader.h"
#include "clip.h"
#include "retarget.h"

namespace dancelm {

struct BvhClipOptions {
  double fps = 0.0;        // > 0: the frame rate the take really has (overrides the file's)
  std::string convention;  // "" : detect from joint names
};

// The retargeting of one file's skeleton onto SMPL (convention, unit, rest alignment).
Retarget bvh_retarget(const Bvh& bvh, const BvhConvention& convention);
// The file's motion in the retargeting's terms (rest frames are the world axes in BVH).
RigMotion bvh_rig_motion(const Bvh& bvh, double fps);

Clip bvh_to_clip(const Bvh& bvh, const BvhClipOptions& options = {});
// read_bvh + bvh_to_clip; fps_override > 0 replaces the file's frame rate.
Clip read_bvh_clip(const std::string& path, double fps_override = 0.0);

}  // namespace dancelm
