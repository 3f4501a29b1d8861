#include "motion/clip.h"

#include <algorithm>
#include <cmath>

#include "base/error.h"

namespace dancelm {

std::vector<Mat3> Clip::local_matrices(int frame) const {
  std::vector<Mat3> out(kSmplJointCount);
  for (int j = 0; j < kSmplJointCount; ++j) out[j] = axis_angle_to_matrix(rotation(frame, j));
  return out;
}

Clip Clip::at_rest(int frames, double fps) {
  Clip c;
  c.fps = fps;
  c.trans.assign(frames, Vec3::Zero());
  c.rotations.assign(static_cast<size_t>(frames) * kSmplJointCount, Vec3::Zero());
  return c;
}

void validate_clip(const Clip& clip, const std::string& what) {
  if (!std::isfinite(clip.fps) || clip.fps <= 0)
    throw Error(what + ": fps must be a positive number, got " + std::to_string(clip.fps));
  if (clip.rotations.size() != clip.trans.size() * kSmplJointCount)
    throw Error(what + ": " + std::to_string(clip.trans.size()) + " translations but " +
                std::to_string(clip.rotations.size()) + " joint rotations (expected 24 per frame)");
  const auto& names = smpl_skeleton().names;
  for (int t = 0; t < clip.frames(); ++t) {
    if (!clip.trans[t].allFinite())
      throw Error(what + ": frame " + std::to_string(t) + ": root translation is NaN or infinite");
    for (int j = 0; j < kSmplJointCount; ++j)
      if (!clip.rotation(t, j).allFinite())
        throw Error(what + ": frame " + std::to_string(t) + ", joint " + names[j] +
                    ": rotation is NaN or infinite");
  }
}

Clip resample(const Clip& clip, double fps) { return resample(clip, fps, 0.0); }

Clip resample(const Clip& clip, double fps, double start) {
  validate_clip(clip, "resample");
  if (!std::isfinite(fps) || fps <= 0)
    throw Error("resample: target fps must be a positive number, got " + std::to_string(fps));
  const int n_in = clip.frames();
  const double duration = n_in > 0 ? (n_in - 1) / clip.fps : 0.0;
  if (!std::isfinite(start) || start < 0 || start > duration + 1e-9)
    throw Error("resample: start must lie within the clip's " + std::to_string(duration) +
                " s, got " + std::to_string(start));
  if (start == 0.0 && (std::abs(fps - clip.fps) < 1e-9 || n_in == 0)) {
    Clip same = clip;
    same.fps = fps;
    return same;
  }
  const int n_out = static_cast<int>(std::floor((duration - start) * fps + 1e-6)) + 1;
  Clip out = Clip::at_rest(n_out, fps);
  for (int k = 0; k < n_out; ++k) {
    const double u = std::min(start * clip.fps + k * clip.fps / fps, static_cast<double>(n_in - 1));
    const int i0 = std::min(static_cast<int>(std::floor(u)), n_in - 1);
    const int i1 = std::min(i0 + 1, n_in - 1);
    const double a = u - i0;
    out.trans[k] = (1.0 - a) * clip.trans[i0] + a * clip.trans[i1];
    for (int j = 0; j < kSmplJointCount; ++j) {
      const Quat q0 = axis_angle_to_quat(clip.rotation(i0, j));
      const Quat q1 = axis_angle_to_quat(clip.rotation(i1, j));
      out.rotation(k, j) = quat_to_axis_angle(q0.slerp(a, q1));
    }
  }
  return out;
}

Clip fold_joints(const Clip& clip, const std::vector<int>& kept) {
  const Skeleton& smpl = smpl_skeleton();
  std::vector<bool> is_kept(kSmplJointCount, false);
  for (int j : kept) {
    if (j < 0 || j >= kSmplJointCount) throw Error("fold_joints: joint index out of range");
    is_kept[j] = true;
  }
  if (!is_kept[0]) throw Error("fold_joints: the kept joints must include the pelvis");
  // For each kept joint, the dropped joints between it and its nearest kept ancestor,
  // outermost first.
  std::vector<std::vector<int>> folded(kSmplJointCount);
  for (int j = 1; j < kSmplJointCount; ++j) {
    if (!is_kept[j]) continue;
    for (int a = smpl.parents[j]; a >= 0 && !is_kept[a]; a = smpl.parents[a])
      folded[j].insert(folded[j].begin(), a);
  }
  Clip out = Clip::at_rest(clip.frames(), clip.fps);
  out.trans = clip.trans;
  for (int t = 0; t < clip.frames(); ++t) {
    for (int j = 0; j < kSmplJointCount; ++j) {
      if (!is_kept[j]) continue;
      if (folded[j].empty()) {
        out.rotation(t, j) = clip.rotation(t, j);
        continue;
      }
      Mat3 r = Mat3::Identity();
      for (int a : folded[j]) r = r * axis_angle_to_matrix(clip.rotation(t, a));
      out.rotation(t, j) = matrix_to_axis_angle(r * axis_angle_to_matrix(clip.rotation(t, j)));
    }
  }
  return out;
}

std::vector<Vec3> clip_joint_positions(const Clip& clip, int frame) {
  if (frame < 0 || frame >= clip.frames())
    throw Error("clip_joint_positions: frame " + std::to_string(frame) + " out of range");
  return forward_kinematics(smpl_skeleton(), clip.trans[frame], clip.local_matrices(frame))
      .positions;
}

}  // namespace dancelm
