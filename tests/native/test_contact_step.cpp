// The sampler's contact step (contact_step.h): its invariants on self-made walks whose
// contacts are known, frame by frame as the generation loop calls it.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "error_of.h"
#include "generate/contact_step.h"
#include "motion/skeleton.h"

namespace dancelm {
namespace {

constexpr double kFps = 30.0;
const int kLeftHip = smpl_joint_index("left_hip"), kLeftKnee = smpl_joint_index("left_knee");
const int kRightHip = smpl_joint_index("right_hip"), kRightKnee = smpl_joint_index("right_knee");

Vec3 ankle_of(const ContactPose& p, int foot) {
  return forward_kinematics(smpl_skeleton(), p.root, p.local).positions[foot_joints()[foot].ankle];
}

// A model's walk, the way a sampler gets it: the root drifts forward at 1 m/s with a bob and
// a turn, the legs swing in counter-phase, every joint jitters a little (seeded), and the
// root's horizontal motion and height do not follow the feet (so the feet would skate).
struct Walk {
  std::vector<ContactPose> poses;
  std::vector<std::array<bool, kFeet>> contact;
};

Walk walk(int frames, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> jitter(0.0, 0.03);
  Walk w;
  for (int t = 0; t < frames; ++t) {
    const double s = t / kFps, phase = 2.0 * M_PI * s / 1.0;  // one stride a second
    ContactPose p;
    p.local.assign(kSmplJointCount, Mat3::Identity());
    for (int j = 0; j < kSmplJointCount; ++j)
      p.local[j] = axis_angle_to_matrix(Vec3(jitter(rng), jitter(rng), jitter(rng)));
    p.local[0] = rotation_about_y(0.3 * s) * p.local[0];
    const double swing = 0.35 * std::sin(phase);
    p.local[kLeftHip] = axis_angle_to_matrix(Vec3(-swing, 0.0, 0.0)) * p.local[kLeftHip];
    p.local[kRightHip] = axis_angle_to_matrix(Vec3(swing, 0.0, 0.0)) * p.local[kRightHip];
    p.local[kLeftKnee] =
        axis_angle_to_matrix(Vec3(0.2 + 0.3 * std::max(0.0, std::sin(phase)), 0, 0));
    p.local[kRightKnee] =
        axis_angle_to_matrix(Vec3(0.2 + 0.3 * std::max(0.0, -std::sin(phase)), 0, 0));
    p.root = Vec3(0.1 * std::sin(s), 0.9 + 0.02 * std::sin(2.0 * phase), 1.0 * s);
    w.poses.push_back(p);
    // Left planted in the first half of each stride, right in the second, both around the
    // changes (double support), and a flight of a few frames at the end.
    const double u = std::fmod(s, 1.0);
    const bool flight = t >= frames - 8;
    w.contact.push_back({!flight && (u < 0.6 || u > 0.95), !flight && u > 0.45});
  }
  return w;
}

struct Steps {
  std::vector<ContactPose> poses;
  std::vector<ContactReport> reports;
  std::vector<ContactState> states;  // after each frame
};

// The distance of a planted foot's ankle from where its plant holds it at frame t.
double distance_from_plant(const Steps& r, int t, int foot) {
  return (ankle_of(r.poses[t], foot) - plant_target(r.states[t].feet[foot], ContactStepSettings()))
      .norm();
}

Steps run(const Walk& w, double floor, const ContactControls& controls,
          const ContactStepSettings& settings = ContactStepSettings()) {
  Steps r;
  ContactState state;
  for (size_t t = 0; t < w.poses.size(); ++t) {
    ContactPose p = w.poses[t];
    r.reports.push_back(contact_step(p, w.contact[t], floor, controls, state, settings));
    r.poses.push_back(std::move(p));
    r.states.push_back(state);
  }
  return r;
}

// The contact phases of a foot: [first, end) frame ranges.
std::vector<std::pair<int, int>> phases(const Walk& w, int foot) {
  std::vector<std::pair<int, int>> out;
  const int T = static_cast<int>(w.contact.size());
  for (int t = 0; t < T;) {
    if (!w.contact[t][foot]) {
      ++t;
      continue;
    }
    int end = t;
    while (end < T && w.contact[end][foot]) ++end;
    out.emplace_back(t, end);
    t = end;
  }
  return out;
}

TEST(ContactStep, TheAnchorFootStaysWhereItWasPlanted) {
  const Walk w = walk(120, 1);
  const ContactStepSettings settings;
  const Steps r = run(w, 0.0, ContactControls(), settings);
  int checked = 0;
  for (int foot = 0; foot < kFeet; ++foot)
    for (auto [a, b] : phases(w, foot)) {
      // Horizontally the plant holds from the landing on; in height from the end of the
      // landing's blend onto the floor.
      const Vec3 planted = ankle_of(r.poses[a], foot);
      const Vec3 landed = ankle_of(r.poses[std::min(b - 1, a + settings.blend_frames)], foot);
      for (int t = a; t < b; ++t) {
        if (r.reports[t].anchor != foot) continue;
        const Vec3 p = ankle_of(r.poses[t], foot);
        EXPECT_NEAR(p.x(), planted.x(), 1e-6) << "foot " << foot << " frame " << t;
        EXPECT_NEAR(p.z(), planted.z(), 1e-6) << "foot " << foot << " frame " << t;
        if (t >= a + settings.blend_frames) {
          EXPECT_NEAR((p - landed).norm(), 0.0, 1e-6) << "foot " << foot << " frame " << t;
          ++checked;
        }
        EXPECT_LT(r.reports[t].error[foot], 1e-9);
      }
    }
  EXPECT_GT(checked, 40);
  // Unplanted, the feet of the model's walk would have moved: the step did something.
  const Vec3 before = ankle_of(w.poses[5], 0), after = ankle_of(w.poses[15], 0);
  EXPECT_GT((after - before).norm(), 0.1);
}

TEST(ContactStep, ALandingComesDownOntoTheFloorWithoutAPop) {
  const Walk w = walk(120, 2);
  const double floor = -0.2;  // below the model's feet: every landing is a descent
  const ContactStepSettings settings;
  const Steps r = run(w, floor, ContactControls(), settings);
  int landed = 0;
  double deepest = 0.0;
  for (int foot = 0; foot < kFeet; ++foot)
    for (auto [a, b] : phases(w, foot)) {
      const int end = a + settings.blend_frames;  // the landing blend is over
      if (end >= b || r.reports[end].error[foot] > 1e-9) continue;
      // The foot as it landed, moved down by the ankle's descent over the blend: its low
      // point is on the floor (the foot turns as the body walks over it, so its low point
      // at a later frame need not be).
      const std::vector<Vec3> at_landing =
          forward_kinematics(smpl_skeleton(), r.poses[a].root, r.poses[a].local).positions;
      const double descent = ankle_of(r.poses[end], foot).y() - ankle_of(r.poses[a], foot).y();
      EXPECT_NEAR(foot_low_point(at_landing, foot) + descent, floor, 1e-9) << "foot " << foot;
      EXPECT_LE(descent, 1e-12) << "foot " << foot;
      deepest = std::min(deepest, descent);
      ++landed;
    }
  EXPECT_GT(landed, 3);
  EXPECT_LT(deepest, -0.1);  // the first landing comes down most of its way
  // The root's height moves by a small fraction of the 0.2 m descent per frame.
  for (size_t t = 1; t < r.poses.size(); ++t)
    EXPECT_LT(std::abs(r.poses[t].root.y() - r.poses[t - 1].root.y()), 0.08) << "frame " << t;
}

TEST(ContactStep, TheSecondFootIsHeldByIkAndItsErrorReported) {
  const Walk w = walk(120, 3);
  const Steps r = run(w, 0.0, ContactControls());
  int both = 0;
  for (size_t t = 0; t < r.poses.size(); ++t) {
    const ContactReport& rep = r.reports[t];
    if (!(rep.planted[0] && rep.planted[1])) continue;
    ++both;
    const int second = 1 - rep.anchor;
    ASSERT_GE(rep.anchor, 0);
    // The error reported is the ankle's distance from its plant target.
    EXPECT_NEAR(rep.error[second], distance_from_plant(r, static_cast<int>(t), second), 1e-12);
    EXPECT_LT(rep.error[second], 0.2) << "frame " << t;
  }
  EXPECT_GT(both, 10);

  // A target out of the leg's reach: IK stretches the leg, the rest is reported.
  ContactState state;
  ContactPose p = w.poses[0];
  contact_step(p, {true, true}, 0.0, ContactControls(), state);
  state.feet[1].ankle += Vec3(0.0, 0.0, 3.0);  // 3 m ahead of where it stands
  p = w.poses[1];
  const ContactReport rep = contact_step(p, {true, true}, 0.0, ContactControls(), state);
  ASSERT_EQ(rep.anchor, 0);
  const Vec3 target = plant_target(state.feet[1], ContactStepSettings());
  EXPECT_NEAR(rep.error[1], (ankle_of(p, 1) - target).norm(), 1e-12);
  EXPECT_GT(rep.error[1], 2.0);
  // ... with the leg stretched straight towards it.
  const WorldPose wp = forward_kinematics(smpl_skeleton(), p.root, p.local);
  const Vec3 hip = wp.positions[kRightHip];
  const Vec3 towards = (target - hip).normalized();
  EXPECT_GT((wp.positions[foot_joints()[1].ankle] - hip).normalized().dot(towards), 0.9999);
}

TEST(ContactStep, AReachableSecondFootLandsExactly) {
  const Walk w = walk(2, 4);
  ContactState state;
  ContactPose p = w.poses[0];
  contact_step(p, {true, true}, 0.0, ContactControls(), state);
  state.feet[1].ankle += Vec3(0.03, 0.02, -0.05);  // a little off: within reach
  p = w.poses[1];
  const ContactReport rep = contact_step(p, {true, true}, 0.0, ContactControls(), state);
  EXPECT_LT(rep.error[1], 1e-9);
  EXPECT_LT(rep.error[0], 1e-9);
}

TEST(ContactStep, ControlledChannelsAreUntouched) {
  const Walk w = walk(90, 5);
  ContactControls controls;
  controls.joints[kRightHip] = controls.joints[kRightKnee] = true;
  controls.joints[foot_joints()[1].ankle] = true;
  const Steps r = run(w, 0.0, controls);
  for (size_t t = 0; t < r.poses.size(); ++t) {
    for (int j : {kRightHip, kRightKnee, foot_joints()[1].ankle})
      EXPECT_EQ(r.poses[t].local[j], w.poses[t].local[j]) << "joint " << j << " frame " << t;
    // Only the legs' joints ever change.
    for (int j = 0; j < kSmplJointCount; ++j) {
      if (j == kLeftHip || j == kLeftKnee || j == foot_joints()[0].ankle) continue;
      EXPECT_EQ(r.poses[t].local[j], w.poses[t].local[j]) << "joint " << j << " frame " << t;
    }
  }
  // A controlled root is the animator's, bit for bit; the planted feet are held by IK from it.
  ContactControls root;
  root.root = true;
  const Steps rr = run(w, 0.0, root);
  for (size_t t = 0; t < rr.poses.size(); ++t) {
    EXPECT_EQ(rr.poses[t].root, w.poses[t].root) << "frame " << t;
    EXPECT_EQ(rr.reports[t].anchor, -1);
    for (int f = 0; f < kFeet; ++f) {
      if (!rr.reports[t].planted[f]) continue;
      EXPECT_NEAR(rr.reports[t].error[f], distance_from_plant(rr, t, f), 1e-12);
    }
  }
  // Where it lands a foot is within its leg's reach: IK holds it there exactly.
  for (int f = 0; f < kFeet; ++f)
    for (auto [a, b] : phases(w, f)) EXPECT_LT(rr.reports[a].error[f], 1e-9) << f << " " << a;
}

TEST(ContactStep, FlightKeepsTheModelsRootOnceTheLiftHasFaded) {
  const Walk w = walk(120, 6);
  const ContactStepSettings settings;
  const Steps r = run(w, -0.1, ContactControls(), settings);
  const int T = static_cast<int>(w.poses.size());
  for (int t = T - 8 + settings.blend_frames; t < T; ++t)
    EXPECT_EQ(r.poses[t].root, w.poses[t].root) << "frame " << t;
  // Over the fade the height correction shrinks each frame.
  double previous = INFINITY;
  for (int t = T - 8; t < T - 8 + settings.blend_frames; ++t) {
    const double c = std::abs(r.poses[t].root.y() - w.poses[t].root.y());
    EXPECT_LE(c, previous);
    previous = c;
  }
  EXPECT_EQ(r.poses[T - 8].root.x(), w.poses[T - 8].root.x());
}

TEST(ContactStep, IsDeterministic) {
  const Walk w = walk(100, 7);
  const Steps a = run(w, 0.05, ContactControls()), b = run(w, 0.05, ContactControls());
  for (size_t t = 0; t < a.poses.size(); ++t) {
    EXPECT_EQ(a.poses[t].root, b.poses[t].root);
    for (int j = 0; j < kSmplJointCount; ++j) EXPECT_EQ(a.poses[t].local[j], b.poses[t].local[j]);
    EXPECT_EQ(a.reports[t].error, b.reports[t].error);
  }
}

TEST(ContactStep, BadInputIsRefusedByName) {
  ContactState state;
  ContactPose p;
  p.local.assign(3, Mat3::Identity());
  EXPECT_NE(error_of([&] {
              contact_step(p, {true, false}, 0.0, ContactControls(), state);
            }).find("3 rotations"),
            std::string::npos);
  p.local.assign(kSmplJointCount, Mat3::Identity());
  ContactControls c;
  c.joints.resize(5);
  EXPECT_NE(error_of([&] { contact_step(p, {true, false}, 0.0, c, state); }).find("5 joints"),
            std::string::npos);
  EXPECT_NE(error_of([&] {
              contact_step(p, {true, false}, NAN, ContactControls(), state);
            }).find("floor"),
            std::string::npos);
}

}  // namespace
}  // namespace dancelm
