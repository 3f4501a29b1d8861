// The contact step inside the generation loop (feet_on_floor.h).
#include "generate/feet_on_floor.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace dancelm {

ContactSummary summarize_contact(const std::vector<ContactReport>& reports) {
  ContactSummary s;
  s.frames = static_cast<int>(reports.size());
  double total = 0.0;
  for (const ContactReport& r : reports) {
    if (r.anchor >= 0) ++s.anchored_frames;
    for (int f = 0; f < kFeet; ++f) {
      if (!r.planted[f]) continue;
      ++s.planted_foot_frames;
      if (f == r.anchor) continue;
      ++s.held_foot_frames;
      total += r.error[f];
      s.max_error = std::max(s.max_error, r.error[f]);
    }
  }
  if (s.held_foot_frames > 0) s.mean_error = total / s.held_foot_frames;
  return s;
}

std::string ContactSummary::to_json() const {
  char text[256];
  std::snprintf(text, sizeof text,
                "{\"frames\": %d, \"planted_foot_frames\": %d, \"anchored_frames\": %d, "
                "\"held_foot_frames\": %d, \"mean_error\": %.9g, \"max_error\": %.9g}",
                frames, planted_foot_frames, anchored_frames, held_foot_frames, mean_error,
                max_error);
  return text;
}

FeetOnFloor::FeetOnFloor(const Tokenizer& tok, const FeetOnFloorSetup& setup)
    : tok_(tok),
      setup_(setup),
      height_floor_(tok.spec().height_from_floor() ? setup.start.floor : 0.0),
      heading_(setup.start.heading),
      position_(setup.start.x, 0.0, setup.start.z),
      solved_(Clip::at_rest(0, tok.spec().fps)),
      row_(tok.channels()) {}

void FeetOnFloor::step(int g, int* bins) {
  const int C = tok_.channels(), B = tok_.bins();
  const double* keyed = &setup_.keyed[static_cast<size_t>(g) * C];
  for (int c = 0; c < C; ++c)
    row_[c] = std::isnan(keyed[c]) ? tok_.bin_centre(c, bins[c]) : keyed[c];
  // The frame as the model drew it, its root stepping from the last solved frame in the
  // heading integrated as decoding integrates it.
  RootState from = setup_.start;
  from.heading = heading_;
  from.x = position_.x();
  from.z = position_.z();
  const Clip drawn = tok_.clip_from_channels(row_, from);
  const int r0 = tok_.spec().root_channel_offset();
  const double heading = wrap_angle(heading_ + row_[r0]);
  ContactPose pose;
  pose.root = drawn.trans[0];
  pose.local = drawn.local_matrices(0);
  const std::vector<Mat3> drawn_local = pose.local;
  const std::array<bool, kFeet> contact = {bins[0] == B - 1, bins[1] == B - 1};
  reports_.push_back(contact_step(pose, contact, setup_.floor, setup_.controls, state_));

  // Written as solved: the joints the step turned (IK) from its matrices, every other one
  // exactly as decoded.
  Clip frame = Clip::at_rest(1, tok_.spec().fps);
  frame.trans[0] = pose.root;
  std::vector<bool> turned(kSmplJointCount);
  for (int j = 0; j < kSmplJointCount; ++j) {
    turned[j] = pose.local[j] != drawn_local[j];
    frame.rotation(0, j) = turned[j] ? matrix_to_axis_angle(pose.local[j]) : drawn.rotation(0, j);
  }
  solved_.trans.push_back(frame.trans[0]);
  solved_.rotations.insert(solved_.rotations.end(), frame.rotations.begin(), frame.rotations.end());

  // Re-binned, so that what the model sees next is what is written: the root's step in the
  // previous frame's heading and its height (the heading and the pelvis's tilt are the
  // model's own), and every joint the step turned, folded as the tokenizer folds.
  auto rebin = [&](int c, double value) {
    if (std::isnan(keyed[c])) bins[c] = tok_.bin_of(c, value);
  };
  const Vec3 step = rotation_about_y(-heading_) * (pose.root - position_);
  rebin(r0 + 1, step.z());  // forward
  rebin(r0 + 2, step.x());  // sideways
  rebin(r0 + 3, pose.root.y() - height_floor_);
  const Skeleton& sk = smpl_skeleton();
  const std::vector<int>& kept = tok_.kept_joints();
  const Clip folded = fold_joints(frame, kept);
  for (size_t i = 1; i < kept.size(); ++i) {
    // The joint, or a dropped joint folded into it, turned.
    bool moved = false;
    for (int j = kept[i]; j >= 0 && !moved; j = sk.parents[j]) {
      if (j != kept[i] && std::find(kept.begin(), kept.end(), j) != kept.end()) break;
      moved = turned[j];
    }
    if (!moved) continue;
    const int c = tok_.spec().joint_channel_offset() + 3 * static_cast<int>(i);
    for (int a = 0; a < 3; ++a) rebin(c + a, folded.rotation(0, kept[i])[a]);
  }
  heading_ = heading;
  position_ = pose.root;
}

}  // namespace dancelm
