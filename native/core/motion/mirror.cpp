#include "motion/mirror.h"

#include <string>

#include "base/error.h"

namespace dancelm {
namespace {

std::vector<int> make_partners() {
  const auto& names = smpl_skeleton().names;
  std::vector<int> partner(kSmplJointCount);
  for (int j = 0; j < kSmplJointCount; ++j) {
    std::string name = names[j];
    if (name.rfind("left_", 0) == 0)
      name = "right_" + name.substr(5);
    else if (name.rfind("right_", 0) == 0)
      name = "left_" + name.substr(6);
    partner[j] = smpl_joint_index(name);
  }
  // The partners must map parents onto parents, or the local rotations would not follow.
  const auto& parents = smpl_skeleton().parents;
  for (int j = 1; j < kSmplJointCount; ++j)
    if (parents[partner[j]] != partner[parents[j]])
      throw Error("smpl_mirror_joints: " + names[j] + " and its partner have unpartnered parents");
  return partner;
}

}  // namespace

const std::vector<int>& smpl_mirror_joints() {
  static const std::vector<int> partners = make_partners();
  return partners;
}

Clip mirror_clip(const Clip& clip) {
  validate_clip(clip, "mirror_clip");
  const auto& partner = smpl_mirror_joints();
  Clip out = Clip::at_rest(clip.frames(), clip.fps);
  for (int t = 0; t < clip.frames(); ++t) {
    const Vec3& p = clip.trans[t];
    out.trans[t] = Vec3(-p.x(), p.y(), p.z());
    for (int j = 0; j < kSmplJointCount; ++j) {
      const Vec3& v = clip.rotation(t, j);
      out.rotation(t, partner[j]) = Vec3(v.x(), -v.y(), -v.z());
    }
  }
  return out;
}

}  // namespace dancelm
