// The floor rule and the feet's low points (floor.h; docs/TRAINING.md, "Floor and foot
// contact").
#include "motion/floor.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "base/error.h"
#include "motion/skeleton.h"

namespace dancelm {

const std::array<FootJoints, kFeet>& foot_joints() {
  static const std::array<FootJoints, kFeet> joints = {
      FootJoints{smpl_joint_index("left_ankle"), smpl_joint_index("left_foot")},
      FootJoints{smpl_joint_index("right_ankle"), smpl_joint_index("right_foot")}};
  return joints;
}

double ankle_rest_height(int foot) {
  // The toe's offset from the ankle points down: the ankle sits that far above the toe.
  return -smpl_skeleton().offsets[foot_joints()[foot].toe].y();
}

double foot_low_point(const std::vector<Vec3>& p, int foot) {
  const FootJoints& f = foot_joints()[foot];
  return std::min(p[f.toe].y(), p[f.ankle].y() - ankle_rest_height(foot));
}

FootTrack foot_track(const std::vector<Vec3>& p, double fps) {
  if (!(fps > 0.0) || !std::isfinite(fps))
    throw Error("foot_track: fps must be positive, got " + std::to_string(fps));
  if (p.size() % kSmplJointCount != 0)
    throw Error("foot_track: " + std::to_string(p.size()) + " positions are not whole frames of " +
                std::to_string(kSmplJointCount) + " joints");
  FootTrack track;
  track.fps = fps;
  track.frames = static_cast<int>(p.size() / kSmplJointCount);
  const int T = track.frames;
  track.low.resize(static_cast<size_t>(T) * kFeet);
  track.speed.assign(static_cast<size_t>(T) * kFeet, 0.0);
  auto at = [&](int t, int joint) -> const Vec3& {
    return p[static_cast<size_t>(t) * kSmplJointCount + joint];
  };
  for (int t = 0; t < T; ++t) {
    const std::vector<Vec3> frame(p.begin() + static_cast<long>(t) * kSmplJointCount,
                                  p.begin() + static_cast<long>(t + 1) * kSmplJointCount);
    for (int f = 0; f < kFeet; ++f)
      track.low[static_cast<size_t>(t) * kFeet + f] = foot_low_point(frame, f);
  }
  if (T < 2) return track;
  for (int t = 0; t < T; ++t) {
    const int a = std::max(0, t - 1), b = std::min(T - 1, t + 1);
    const double rate = fps / (b - a);
    for (int f = 0; f < kFeet; ++f) {
      const FootJoints& j = foot_joints()[f];
      const double ankle = (at(b, j.ankle) - at(a, j.ankle)).norm() * rate;
      const double toe = (at(b, j.toe) - at(a, j.toe)).norm() * rate;
      track.speed[static_cast<size_t>(t) * kFeet + f] = std::min(ankle, toe);
    }
  }
  return track;
}

FootTrack foot_track(const Clip& clip) {
  validate_clip(clip, "foot_track");
  std::vector<Vec3> p;
  p.reserve(static_cast<size_t>(clip.frames()) * kSmplJointCount);
  for (int t = 0; t < clip.frames(); ++t) {
    const std::vector<Vec3> frame = clip_joint_positions(clip, t);
    p.insert(p.end(), frame.begin(), frame.end());
  }
  return foot_track(p, clip.fps);
}

double floor_of_series(const std::vector<double>& lowest, const std::vector<double>& speed,
                       double fps, const FloorRule& rule) {
  const int T = static_cast<int>(lowest.size());
  if (T == 0) throw Error("floor: no frames");
  if (speed.size() != lowest.size())
    throw Error("floor: " + std::to_string(speed.size()) + " speeds for " + std::to_string(T) +
                " heights");
  if (!(fps > 0.0) || !std::isfinite(fps))
    throw Error("floor: fps must be positive, got " + std::to_string(fps));
  for (int t = 0; t < T; ++t)
    if (!std::isfinite(lowest[t]) || !std::isfinite(speed[t]))
      throw Error("floor: frame " + std::to_string(t) + " has a NaN or infinite height or speed");
  // The glitch-proof lowest: the minimum after a running median (a glitch shorter than
  // half the window cannot reach it).
  const int half = std::max(1, static_cast<int>(std::lround(rule.glitch_seconds * fps / 2.0)));
  double lowest_robust = INFINITY;
  std::vector<double> window;
  for (int t = 0; t < T; ++t) {
    window.clear();
    for (int u = std::max(0, t - half); u <= std::min(T - 1, t + half); ++u)
      window.push_back(lowest[u]);
    std::nth_element(window.begin(), window.begin() + window.size() / 2, window.end());
    lowest_robust = std::min(lowest_robust, window[window.size() / 2]);
  }
  std::vector<double> support;
  for (int t = 0; t < T; ++t)
    if (speed[t] < rule.still_speed && lowest[t] <= lowest_robust + rule.band)
      support.push_back(lowest[t]);
  // No support: no evidence of where the floor is, only a bound (no foot goes through it).
  if (support.empty()) return *std::min_element(lowest.begin(), lowest.end());
  const size_t mid = support.size() / 2;
  std::nth_element(support.begin(), support.begin() + mid, support.end());
  double median = support[mid];
  if (support.size() % 2 == 0) {
    median = (median + *std::max_element(support.begin(), support.begin() + mid)) / 2.0;
  }
  return median;
}

double floor_of_track(const FootTrack& track, const FloorRule& rule) {
  std::vector<double> lowest(track.frames), speed(track.frames);
  for (int t = 0; t < track.frames; ++t) {
    const int f = track.low_at(t, 0) <= track.low_at(t, 1) ? 0 : 1;
    lowest[t] = track.low_at(t, f);
    speed[t] = track.speed_at(t, f);
  }
  return floor_of_series(lowest, speed, track.fps, rule);
}

double clip_floor(const Clip& clip, const FloorRule& rule) {
  return floor_of_track(foot_track(clip), rule);
}

}  // namespace dancelm
