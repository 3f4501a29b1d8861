// The BVH conventions (joint names, units, axes of the BVH skeletons the mapping engine knows
// by name) live in the engine (mapping/skeleton_conventions.h); this adds the unit of a
// parsed file.
#pragma once
#include "bvh/bvh_reader.h"
#include "mapping/skeleton_conventions.h"

namespace dancelm {

// The unit of `bvh` among the convention's, judged by leg length against SMPL's.
const BvhUnit& bvh_unit(const BvhConvention& convention, const Bvh& bvh);

}  // namespace dancelm
