// The unit of a parsed BVH file among its convention's (see bvh_conventions.h).
#include "bvh/bvh_conventions.h"

namespace dancelm {

const BvhUnit& bvh_unit(const BvhConvention& convention, const Bvh& bvh) {
  return convention_unit(convention, bvh.skeleton, bvh.source);
}

}  // namespace dancelm
