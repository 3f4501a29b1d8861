// A parsed BVH onto a Clip: the mapping engine's map of its skeleton (mapping/skeleton_map.h:
// a known convention by joint names, else the hierarchy and rest pose; or a map file), through
// the one retargeting mechanism (retarget.h) that also serves Blender rigs.
#pragma once
#include <string>

#include "bvh/bvh_conventions.h"
#include "bvh/bvh_reader.h"
#include "mapping/skeleton_map.h"
#include "motion/clip.h"
#include "motion/retarget.h"

namespace dancelm {

struct BvhClipOptions {
  double fps = 0.0;        // > 0: the frame rate the take really has (overrides the file's)
  std::string convention;  // "" : detect (the engine)
  std::string map_file;    // a rig map JSON naming the file's joints (overrides detection)
};

// The engine's map of a file's skeleton as the options ask: the named convention, the map
// file (axes and unit measured from the rest pose unless the file gives them), or detection.
SkeletonMap bvh_skeleton_map(const Bvh& bvh, const BvhClipOptions& options = {});
// The retargeting of one file's skeleton onto SMPL with that map.
Retarget bvh_retarget(const Bvh& bvh, const SkeletonMap& map);
Retarget bvh_retarget(const Bvh& bvh, const BvhConvention& convention);
// The file's motion in the retargeting's terms (rest frames are the world axes in BVH).
RigMotion bvh_rig_motion(const Bvh& bvh, double fps);

Clip bvh_to_clip(const Bvh& bvh, const BvhClipOptions& options = {});
// read_bvh + bvh_to_clip; fps_override > 0 replaces the file's frame rate; map_file as above.
Clip read_bvh_clip(const std::string& path, double fps_override = 0.0,
                   const std::string& map_file = "");

}  // namespace dancelm
