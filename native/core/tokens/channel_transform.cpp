// The channel transform: a Clip <-> one row of channel values per frame (docs/FORMAT.md
// 2.1, 2.2 and 2.4). Root channels are steps in the previous frame's heading, so decoding
// integrates them from a starting RootState.
#include "tokens/channel_transform.h"

#include <cmath>

#include "base/error.h"
#include "motion/floor.h"
#include "motion/foot_contact.h"

namespace dancelm {

ChannelTransform::ChannelTransform(const TokenizerSpec& spec)
    : fps_(spec.fps),
      root_channels_(spec.root_channels),
      height_from_floor_(spec.height_from_floor()),
      contact_channels_(spec.contact_channels) {
  for (const auto& j : spec.joints) kept_.push_back(smpl_joint_index(j));
  for (const auto& c : spec.channels) names_.push_back(c.name);
}

double ChannelTransform::floor_height(const Clip& input) const {
  if (!height_from_floor_) return 0.0;
  validate_clip(input, "clip");
  return clip_floor(resample(input, fps_));
}

std::vector<double> ChannelTransform::channel_values(const Clip& input) const {
  validate_clip(input, "clip");
  const Clip at_fps = resample(input, fps_);
  // The floor and the contacts come from the whole skeleton (feet and toes), before folding.
  const double floor = height_from_floor_ ? clip_floor(at_fps) : 0.0;
  std::vector<uint8_t> contacts;  // frames x 2, left then right (foot_contact.h)
  if (contact_channels_) contacts = foot_contact(at_fps);
  const Clip clip = fold_joints(at_fps, kept_);
  const int C = channels();
  std::vector<double> values(static_cast<size_t>(clip.frames()) * C);
  double prev_heading = 0.0;
  Vec3 prev_position = Vec3::Zero();
  for (int t = 0; t < clip.frames(); ++t) {
    double* row = &values[static_cast<size_t>(t) * C];
    double heading;
    Mat3 tilt;
    split_heading(axis_angle_to_matrix(clip.rotation(t, 0)), &heading, &tilt);
    if (t == 0) {  // no previous frame: the first step is zero
      prev_heading = heading;
      prev_position = clip.trans[0];
    }
    int c = 0;
    if (contact_channels_) {
      row[c++] = contacts[static_cast<size_t>(t) * 2] ? 1.0 : 0.0;
      row[c++] = contacts[static_cast<size_t>(t) * 2 + 1] ? 1.0 : 0.0;
    }
    if (root_channels_) {
      const Vec3 step = rotation_about_y(-prev_heading) * (clip.trans[t] - prev_position);
      row[c++] = wrap_angle(heading - prev_heading);
      row[c++] = step.z();  // forward
      row[c++] = step.x();  // sideways (towards the dancer's left)
      row[c++] = clip.trans[t].y() - floor;
    }
    for (int j : kept_) {
      const Vec3 v = (j == 0 && root_channels_) ? matrix_to_axis_angle(tilt) : clip.rotation(t, j);
      row[c++] = v.x();
      row[c++] = v.y();
      row[c++] = v.z();
    }
    prev_heading = heading;
    prev_position = clip.trans[t];
  }
  return values;
}

Clip ChannelTransform::clip_from_channels(const std::vector<double>& values,
                                          const RootState& start) const {
  const int C = channels();
  if (values.size() % C != 0)
    throw Error("channel values: " + std::to_string(values.size()) + " is not a multiple of " +
                std::to_string(C) + " channels");
  const int T = static_cast<int>(values.size() / C);
  Clip clip = Clip::at_rest(T, fps_);
  double heading = start.heading;
  double x = start.x, z = start.z;
  for (int t = 0; t < T; ++t) {
    const double* row = &values[static_cast<size_t>(t) * C];
    for (int c = 0; c < C; ++c)
      if (!std::isfinite(row[c]))
        throw Error("channel values: frame " + std::to_string(t) + ", channel " + names_[c] +
                    " is NaN or infinite");
    int c = contact_channels_ ? kContactChannels : 0;
    double height = 0.0;
    if (root_channels_) {
      const double previous = heading;
      heading = wrap_angle(heading + row[c++]);
      const double forward = row[c++], sideways = row[c++];
      height = row[c++] + (height_from_floor_ ? start.floor : 0.0);
      const Vec3 step = rotation_about_y(previous) * Vec3(sideways, 0.0, forward);
      x += step.x();
      z += step.z();
    }
    clip.trans[t] = Vec3(x, height, z);
    for (int j : kept_) {
      Vec3 v(row[c], row[c + 1], row[c + 2]);
      c += 3;
      if (j == 0 && root_channels_)
        v = matrix_to_axis_angle(rotation_about_y(heading) * axis_angle_to_matrix(v));
      clip.rotation(t, j) = v;
    }
  }
  return clip;
}

RootState root_state_at(const Clip& clip, int frame) {
  if (frame < 0 || frame >= clip.frames())
    throw Error("root_state_at: frame " + std::to_string(frame) + " out of range");
  double heading;
  Mat3 tilt;
  split_heading(axis_angle_to_matrix(clip.rotation(frame, 0)), &heading, &tilt);
  return {heading, clip.trans[frame].x(), clip.trans[frame].z(), 0.0};
}

}  // namespace dancelm
