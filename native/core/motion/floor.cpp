// PROVISIONAL stand-in: the 5th percentile of each frame's lowest foot joint.
#include "floor.h"

#include <algorithm>

namespace dancelm {

double clip_floor(const Clip& clip) {
  if (clip.frames() == 0) return 0.0;
  const int feet[] = {smpl_joint_index("left_ankle"), smpl_joint_index("right_ankle"),
                      smpl_joint_index("left_foot"), smpl_joint_index("right_foot")};
  std::vector<double> lowest;
  for (int t = 0; t < clip.frames(); ++t) {
    const auto p = clip_joint_positions(clip, t);
    double m = p[feet[0]].y();
    for (int j : feet) m = std::min(m, p[j].y());
    lowest.push_back(m);
  }
  const size_t k = lowest.size() / 20;
  std::nth_element(lowest.begin(), lowest.begin() + k, lowest.end());
  return lowest[k];
}

}  // namespace dancelm
