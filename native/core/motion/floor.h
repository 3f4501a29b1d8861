// The feet of a clip (their low points and speeds, from forward kinematics) and the one
// floor rule that the tokenizer, the sampler, the evaluation and the render share
// (docs/TRAINING.md, "Floor and foot contact").
#pragma once
#include <array>
#include <vector>

#include "motion/clip.h"

namespace dancelm {

constexpr int kFeet = 2;  // 0 = left, 1 = right

// The SMPL joints of a foot: its ankle and its toe (SMPL's "foot" joint).
struct FootJoints {
  int ankle;
  int toe;
};
const std::array<FootJoints, kFeet>& foot_joints();
// How far the ankle sits above the toe joint at rest (SMPL neutral body), metres.
double ankle_rest_height(int foot);

// The foot's low point at one frame, from the world positions of the 24 SMPL joints: the
// lower of the toe's height and the ankle's height less its rest height above the toe, so
// a flat foot, a foot on its toes and a foot on its heel all read about the same on a floor.
double foot_low_point(const std::vector<Vec3>& joint_positions, int foot);

// Per frame and foot (frame-major, left then right): the low point's height (world Y) and
// the foot's speed, the slower of its ankle and toe (a foot pivoting on its heel or its
// ball is still at one of them), m/s by central differences (one-sided at the ends).
struct FootTrack {
  double fps = 30.0;
  int frames = 0;
  std::vector<double> low;    // frames * kFeet
  std::vector<double> speed;  // frames * kFeet
  double low_at(int t, int foot) const { return low[static_cast<size_t>(t) * kFeet + foot]; }
  double speed_at(int t, int foot) const { return speed[static_cast<size_t>(t) * kFeet + foot]; }
};
// From the world positions of every frame (frames * 24, frame-major).
FootTrack foot_track(const std::vector<Vec3>& joint_positions, double fps);
// From a Clip (forward kinematics of every frame at the clip's own fps).
FootTrack foot_track(const Clip& clip);

// The rule's constants (measured on the CMU and AIST++ takes, docs/TRAINING.md).
struct FloorRule {
  double still_speed = 0.15;    // m/s: the lower foot this slow supports the body
  double band = 0.10;           // m: support frames within this of the glitch-proof lowest
  double glitch_seconds = 0.1;  // the running median's window against one-frame glitches
};

// The floor of a series: per frame the lowest height of the body's support points
// (`lowest`) and that point's speed (`speed`, m/s). The floor is the median of `lowest`
// over the support frames: frames whose lowest point is still (speed < still_speed) and
// within `band` of the glitch-proof lowest (the minimum of `lowest` after a running
// median over glitch_seconds). With no support frame (a clip in the air: a jump) nothing
// says where the floor is but that no foot is under it: the floor is the lowest point of
// the series. Throws dancelm::Error
// for no frames, a size mismatch or a non-finite value.
double floor_of_series(const std::vector<double>& lowest, const std::vector<double>& speed,
                       double fps, const FloorRule& rule = FloorRule());

// The floor of a clip's feet: the series of the lower foot's low point per frame.
double floor_of_track(const FootTrack& track, const FloorRule& rule = FloorRule());
double clip_floor(const Clip& clip, const FloorRule& rule = FloorRule());

}  // namespace dancelm
