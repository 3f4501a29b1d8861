#include "tokens/control_keys.h"

#include <algorithm>
#include <set>

#include "base/error.h"
#include "tokens/controlled_channels.h"

namespace dancelm {

Clip apply_control_keys(const Tokenizer& tok, const Clip& generated, const Clip& control,
                        int control_offset, const std::vector<std::string>& joints,
                        const RootState& start) {
  if (joints.empty()) return generated;
  const int C = tok.channels(), T = generated.frames();
  if (control.frames() < control_offset + T)
    throw Error("the control clip is shorter than the generated range");
  std::vector<double> values = tok.channel_values(generated);
  const std::vector<double> keyed = tok.channel_values(control);
  for (const auto& joint : joints)
    for (int c : controlled_channels(tok, joint))
      for (int g = 0; g < T; ++g)
        values[static_cast<size_t>(g) * C + c] =
            keyed[static_cast<size_t>(control_offset + g) * C + c];
  // Controlled root: integrate the animator's own steps from the animator's own state at the
  // frame before the range, so positions and heading are theirs (the prompt's last frame may
  // stand elsewhere).
  const bool root = std::find(joints.begin(), joints.end(), "root") != joints.end();
  Clip out = tok.clip_from_channels(
      values, root ? tok.start_state(control, std::max(0, control_offset - 1)) : start);
  out.fps = generated.fps;

  apply_control_bones(tok, out, control, control_offset, joints);
  return out;
}

void apply_control_bones(const Tokenizer& tok, Clip& out, const Clip& control, int control_offset,
                         const std::vector<std::string>& joints) {
  const int T = out.frames();
  if (control.frames() < control_offset + T)
    throw Error("the control clip is shorter than the generated range");
  const Skeleton& skel = smpl_skeleton();
  const std::vector<int>& kept_joints = tok.kept_joints();
  const std::set<int> kept(kept_joints.begin(), kept_joints.end());
  for (const auto& joint : joints) {
    if (joint == "root" || joint == "pelvis") continue;
    // The joint and the dropped joints between it and its nearest kept ancestor.
    std::vector<int> bones = {smpl_joint_index(joint)};
    for (int p = skel.parents[bones[0]]; p >= 0 && !kept.count(p); p = skel.parents[p])
      bones.push_back(p);
    for (int g = 0; g < T; ++g)
      for (int b : bones) out.rotation(g, b) = control.rotation(control_offset + g, b);
  }
}

}  // namespace dancelm
