// Left-right mirroring of SMPL motion, for data augmentation: the dance as the dancer's
// mirror image would perform it.
//
// SMPL's frame has Y up, the body facing +Z and its left at +X, so the mirror is the
// reflection M = diag(-1, 1, 1) (x -> -x). A mirrored body puts joint j's motion on its
// partner sigma(j) (left_hip <-> right_hip, ...; the pelvis, spine, neck and head are their
// own partners), with world orientation M G_j M and world position M p_j. Because sigma
// maps SMPL's parents onto parents, the local rotations follow the same rule,
// L'_sigma(j) = M L_j M, and for an axis-angle vector v that is exactly (x, y, z) ->
// (x, -y, -z) (M R(v) M = R(det(M) M v)). The root translation becomes (-x, y, z).
//
// So mirroring is exact and mirroring twice gives back the same numbers. World joint
// rotations of the mirrored clip are the reflected ones for any skeleton; world positions
// are the reflected ones for a left-right symmetric rest skeleton. SMPL's neutral rest
// offsets are not symmetric (the neck's offset leans 13 mm to one side, a hip's offset
// differs from its reflected partner's by 9 mm), so on SMPL's own skeleton the mirrored
// positions differ from the reflected ones by the asymmetry summed along the chain, at
// most 7 cm at the head and hands.
#pragma once
#include <vector>

#include "motion/clip.h"

namespace dancelm {

// SMPL index of each joint's mirror partner, in SMPL order.
const std::vector<int>& smpl_mirror_joints();

// The mirrored clip (same fps and frame count).
Clip mirror_clip(const Clip& clip);

}  // namespace dancelm
