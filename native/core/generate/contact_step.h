// The sampler's contact step (docs/TRAINING.md, "The contact step"): one frame's decoded pose,
// the frame's contact flags and a small state in; the pose with its feet planted out. While
// a foot is in contact its ankle stays where it was planted; the root (horizontal motion and
// height) is solved from one planted foot, the anchor, and the frame's joint angles; a second
// planted foot is held by two-bone IK on its leg when the animator does not control that leg,
// and what is left of its error is reported. A foot that lands is lowered onto the floor over
// blend_frames, and when the last foot lifts the root's height correction fades out over
// blend_frames, so the root does not pop. Flight phases keep the model's own root. A
// controlled root stays the animator's; every planted foot is then held by IK from it.
// Pure: the same inputs give the same outputs, bit for bit.
#pragma once
#include <array>
#include <vector>

#include "motion/floor.h"

namespace dancelm {

// One frame's pose in SMPL space: the pelvis position (world, metres) and the 24 local
// rotations (local[0] is the pelvis's world orientation, heading included).
struct ContactPose {
  Vec3 root = Vec3::Zero();
  std::vector<Mat3> local;
};

// What the animator controls: the root's translation, and joints (24 flags, SMPL order)
// whose rotations the step never changes. A leg whose hip or knee is controlled gets no IK.
struct ContactControls {
  bool root = false;
  std::vector<bool> joints = std::vector<bool>(kSmplJointCount, false);
};

struct ContactStepSettings {
  int blend_frames = 4;  // a landing's descent onto the floor and a lift-off's fade, frames
};

// One foot's plant: the ankle's position once landed on the floor, how far above that the
// foot came down (the landing blend lowers it from there) and the frames since it landed.
struct FootPlant {
  bool planted = false;
  Vec3 ankle = Vec3::Zero();
  double landing_height = 0.0;
  int frames = 0;
};

// Carried from one frame to the next; start from ContactState().
struct ContactState {
  std::array<FootPlant, kFeet> feet;
  int anchor = -1;                 // the foot the root was solved from at the last frame
  double height_correction = 0.0;  // solved minus the model's root height, last contact frame
  int frames_since_release = 0;
};

struct ContactReport {
  int anchor = -1;  // the foot the root was solved from, or -1
  std::array<bool, kFeet> planted = {false, false};
  std::array<double, kFeet> error = {0.0, 0.0};  // planted ankle's distance from its plant, m
};

// Where a planted foot's ankle is held at this frame: the plant, raised by what is left of
// the landing blend.
Vec3 plant_target(const FootPlant& plant, const ContactStepSettings& settings);

// The step: `pose` in, the solved pose out. `contact` says which feet the frame has in
// contact (the model's contact channels); `floor` is the world height of the floor (the
// prompt's, floor.h, or 0). Throws dancelm::Error for a pose without 24 rotations or
// controls without 24 joints.
ContactReport contact_step(ContactPose& pose, const std::array<bool, kFeet>& contact, double floor,
                           const ContactControls& controls, ContactState& state,
                           const ContactStepSettings& settings = ContactStepSettings());

}  // namespace dancelm
