// BVH writer for Clips on the SMPL skeleton; bvh_reader.h reads any BVH back.
#pragma once
#include <string>

#include "motion/clip.h"

namespace dancelm {

// Writes a Clip as BVH on the SMPL skeleton (metres, joints named as SMPL, root with six
// channels, every other joint with three, ZYX order), with enough digits that reading it
// back reproduces the Clip to better than 1e-5. Written to a temporary name, then renamed.
void write_bvh(const Clip& clip, const std::string& path);
// The same text, without touching the file system.
std::string format_bvh(const Clip& clip);

}  // namespace dancelm
