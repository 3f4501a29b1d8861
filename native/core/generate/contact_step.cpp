// The sampler's contact step (contact_step.h; docs/TRAINING.md, "The contact step").
#include "generate/contact_step.h"

#include <cmath>
#include <string>

#include "base/error.h"
#include "motion/skeleton.h"

namespace dancelm {

namespace {

// 0 -> 1 over `frames` steps: frame n of a blend (n = 0 the first) weighs smoothstep((n+1) /
// (frames+1)), 1 from n = frames on; with frames = 0 it is 1 at once.
double blend_weight(int n, int frames) {
  if (frames <= 0 || n >= frames) return 1.0;
  const double s = static_cast<double>(n + 1) / (frames + 1);
  return s * s * (3.0 - 2.0 * s);
}

struct Leg {
  int hip, knee, ankle;
};

Leg leg_of(int foot) {
  const char* side = foot == 0 ? "left" : "right";
  return {smpl_joint_index(std::string(side) + "_hip"),
          smpl_joint_index(std::string(side) + "_knee"), foot_joints()[foot].ankle};
}

Mat3 rotation_about(const Vec3& axis, double angle) {
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}

// Two-bone IK: turns the knee in its bend plane, then the hip, so the ankle reaches `target`
// (as near as the leg's lengths allow). With `keep_ankle` the ankle's world orientation is
// kept (its local rotation takes the change), so a planted foot stays as the model posed it.
void two_bone_ik(const Skeleton& sk, const Vec3& root, std::vector<Mat3>& local, const Leg& leg,
                 const Vec3& target, bool keep_ankle) {
  const WorldPose w = forward_kinematics(sk, root, local);
  const Vec3 h = w.positions[leg.hip], k = w.positions[leg.knee], a = w.positions[leg.ankle];
  const Vec3 thigh = h - k, shank = a - k;
  const double l1 = thigh.norm(), l2 = shank.norm();
  const double reach = (target - h).norm();
  const double d = std::clamp(reach, std::abs(l1 - l2) + 1e-9, l1 + l2 - 1e-9);
  const double current = std::acos(std::clamp(thigh.dot(shank) / (l1 * l2), -1.0, 1.0));
  const double wanted =
      std::acos(std::clamp((l1 * l1 + l2 * l2 - d * d) / (2.0 * l1 * l2), -1.0, 1.0));
  Vec3 axis = thigh.cross(shank);
  // A straight leg has no bend plane: bend about the knee's own hinge (SMPL's knee flexes
  // about its local +x, which turns the shank backwards; the interior angle then shrinks).
  if (axis.norm() < 1e-6 * l1 * l2) axis = -(w.rotations[leg.knee] * Vec3::UnitX());
  const Mat3 bend = rotation_about(axis, wanted - current);
  const Mat3 knee_world = bend * w.rotations[leg.knee];
  const Vec3 ankle_bent = k + knee_world * sk.offsets[leg.ankle];
  const Vec3 from = ankle_bent - h, to = target - h;
  const Mat3 swing =
      (from.norm() > 1e-12 && to.norm() > 1e-12) ? minimal_rotation(from, to) : Mat3::Identity();
  const Mat3& parent = w.rotations[sk.parents[leg.hip]];
  const Mat3 hip_world = swing * w.rotations[leg.hip];
  local[leg.hip] = parent.transpose() * hip_world;
  const Mat3 knee_new = swing * knee_world;
  local[leg.knee] = hip_world.transpose() * knee_new;
  if (keep_ankle) local[leg.ankle] = knee_new.transpose() * w.rotations[leg.ankle];
}

}  // namespace

Vec3 plant_target(const FootPlant& plant, const ContactStepSettings& settings) {
  const double left = 1.0 - blend_weight(plant.frames, settings.blend_frames);
  return plant.ankle + Vec3(0.0, left * plant.landing_height, 0.0);
}

ContactReport contact_step(ContactPose& pose, const std::array<bool, kFeet>& contact, double floor,
                           const ContactControls& controls, ContactState& state,
                           const ContactStepSettings& settings) {
  const Skeleton& sk = smpl_skeleton();
  if (static_cast<int>(pose.local.size()) != kSmplJointCount)
    throw Error("contact step: the pose has " + std::to_string(pose.local.size()) +
                " rotations, expected " + std::to_string(kSmplJointCount));
  if (static_cast<int>(controls.joints.size()) != kSmplJointCount)
    throw Error("contact step: controls name " + std::to_string(controls.joints.size()) +
                " joints, expected " + std::to_string(kSmplJointCount));
  if (!std::isfinite(floor)) throw Error("contact step: the floor is NaN or infinite");

  // Feet that stay in contact keep their plants; a foot that lifts loses its own.
  std::array<bool, kFeet> lands = {false, false};
  for (int f = 0; f < kFeet; ++f) {
    FootPlant& plant = state.feet[f];
    if (!contact[f])
      plant = FootPlant();
    else if (plant.planted)
      ++plant.frames;
    else
      lands[f] = true;
  }
  // A foot that lands is planted where it came down, its low point on the floor.
  auto plant_at = [&](int f, const WorldPose& pose_now) {
    FootPlant& plant = state.feet[f];
    plant.planted = true;
    plant.frames = 0;
    plant.landing_height = foot_low_point(pose_now.positions, f) - floor;
    plant.ankle = pose_now.positions[foot_joints()[f].ankle] - Vec3(0.0, plant.landing_height, 0.0);
    lands[f] = false;
  };

  // The anchor: the foot it was (while it stays planted), else the one planted longest, the
  // left on a tie; else a foot that lands now. None when the root is the animator's.
  const WorldPose model = forward_kinematics(sk, pose.root, pose.local);
  int anchor = -1;
  if (!controls.root) {
    if (state.anchor >= 0 && state.feet[state.anchor].planted) anchor = state.anchor;
    for (int f = 0; f < kFeet && anchor < 0; ++f) {
      const FootPlant& other = state.feet[1 - f];
      if (state.feet[f].planted && (!other.planted || state.feet[f].frames >= other.frames))
        anchor = f;
    }
    for (int f = 0; f < kFeet && anchor < 0; ++f)
      if (lands[f]) {
        plant_at(f, model);
        anchor = f;
      }
  }
  const double model_height = pose.root.y();
  if (anchor >= 0) {
    // The root that puts the anchor's ankle on its plant, with the frame's joint angles.
    const Vec3 ankle_offset = model.positions[foot_joints()[anchor].ankle] - pose.root;
    pose.root = plant_target(state.feet[anchor], settings) - ankle_offset;
    state.height_correction = pose.root.y() - model_height;
    state.frames_since_release = 0;
  } else if (!controls.root) {
    // Flight: the model's own root, its height correction fading out since the last lift.
    const double keep = 1.0 - blend_weight(state.frames_since_release, settings.blend_frames);
    pose.root.y() += keep * state.height_correction;
    ++state.frames_since_release;
  }
  state.anchor = anchor;
  // Other feet that land now are planted where they come down in the solved body.
  if (lands[0] || lands[1]) {
    const WorldPose solved_root = forward_kinematics(sk, pose.root, pose.local);
    for (int f = 0; f < kFeet; ++f)
      if (lands[f]) plant_at(f, solved_root);
  }

  ContactReport report;
  report.anchor = anchor;
  for (int f = 0; f < kFeet; ++f) {
    report.planted[f] = state.feet[f].planted;
    if (!state.feet[f].planted || f == anchor) continue;
    const Leg leg = leg_of(f);
    if (controls.joints[leg.hip] || controls.joints[leg.knee]) continue;
    two_bone_ik(sk, pose.root, pose.local, leg, plant_target(state.feet[f], settings),
                !controls.joints[leg.ankle]);
  }
  const WorldPose solved = forward_kinematics(sk, pose.root, pose.local);
  for (int f = 0; f < kFeet; ++f)
    if (state.feet[f].planted)
      report.error[f] =
          (solved.positions[foot_joints()[f].ankle] - plant_target(state.feet[f], settings)).norm();
  return report;
}

}  // namespace dancelm
