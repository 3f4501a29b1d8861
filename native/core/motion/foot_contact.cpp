// PROVISIONAL stand-in: a foot is in contact when its toe is near the floor and slow.
#include "foot_contact.h"

#include "floor.h"

namespace dancelm {

std::vector<uint8_t> foot_contact(const Clip& clip) {
  const double floor = clip_floor(clip);
  const int toes[2] = {smpl_joint_index("left_foot"), smpl_joint_index("right_foot")};
  std::vector<uint8_t> out(static_cast<size_t>(clip.frames()) * 2);
  std::vector<Vec3> prev;
  for (int t = 0; t < clip.frames(); ++t) {
    const auto p = clip_joint_positions(clip, t);
    for (int f = 0; f < 2; ++f) {
      const Vec3& q = p[toes[f]];
      const double speed = t > 0 ? (q - prev[toes[f]]).norm() * clip.fps : 0.0;
      out[static_cast<size_t>(t) * 2 + f] = q.y() - floor < 0.06 && speed < 0.8;
    }
    prev = p;
  }
  return out;
}

}  // namespace dancelm
