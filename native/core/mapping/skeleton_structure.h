// The mapping of a skeleton by its structure: names only propose the hands, the feet and the
// head (bone_names.h); the hierarchy decides every other joint, by its place on the chains
// between them, and the rest pose decides the sides, the axes, the unit and the pose.
//
// The rules (docs/FORMAT.md, "Rig maps"):
// - the chest (SMPL spine3) is where the two arms and the head's chain meet; the pelvis is
//   where the two legs and that chain meet (an upper-body rig: the hips-named joint below the
//   chest, else the top of the hierarchy);
// - on every chain, helper bones (IK, pole, control, end, face, prop) are set aside, a twist or
//   roll bone joins the chain of the bone above it, and of joints at one place the last (the
//   one that turns the next bone) counts;
// - the spine (pelvis to chest) of one to n bones is shared out among spine1..spine3, the chest
//   always spine3, further bones joining a chain; the chest-to-head chain gives the neck (its
//   first bone, the rest in its chain) and the head;
// - an arm (chest to hand) ends in collar, upper arm, forearm, hand: its last four bones, or
//   three when there is no collar; a leg (pelvis to foot) in thigh, shin, foot; the toe is the
//   foot's child towards its farthest end, SMPL's hand joint the hand's child towards the
//   middle finger;
// - the body's up is from the ankles to the pelvis, its forward from the ankles to the toes (or
//   the knees' bend, or the side names), its left up x forward; the chains are given their
//   sides by the rest pose, and a warning says where the names disagree;
// - the unit is the one (metre, centimetre, ...) that makes the body's height closest to SMPL's.
#pragma once
#include <string>
#include <vector>

#include "mapping/rig_profiles.h"
#include "motion/rotation.h"

namespace dancelm {

// A skeleton as the engine reads it: names, parents (-1: a root; in any order) and rest world
// positions (any axes, any unit).
struct SkeletonInput {
  std::vector<std::string> names;
  std::vector<int> parents;
  std::vector<Vec3> rest_positions;

  int size() const { return static_cast<int>(names.size()); }
  // Throws dancelm::Error naming `what` and the joint for sizes that disagree, parents out of
  // range or in a cycle, names repeated or empty, positions not finite.
  void validate(const std::string& what) const;
};

// What the rest pose says of the body.
struct RestFrame {
  Mat3 axis_conversion = Mat3::Identity();  // skeleton axes -> SMPL's (Y up, facing +Z)
  double unit_scale = 1.0;                  // metres per skeleton unit
  std::string unit_label = "metres";
  std::string facing_from;  // "toes", "knees" or "names"
  std::string pose;         // "T-pose", "A-pose" or "arms down"
  double height = 0.0;      // pelvis-to-head plus leg, in the skeleton's units
  std::vector<std::string> warnings;
};

// The engine's minimum joint set: a full body needs every one; an upper-body rig (no legs)
// needs those that are not legs and gets no legs and no root travel.
const std::vector<std::string>& required_smpl_joints();
bool is_leg_joint(const std::string& smpl_joint);

struct StructureMap {
  bool ok = false;
  std::vector<std::string> problems;  // why not, naming what is missing or wrong
  ProfileMatch match;                 // bones, chains and chain modes found
  std::vector<double> confidence;     // per SMPL joint (0: unmapped)
  std::vector<std::string> reasons;   // per SMPL joint
  std::vector<std::string> warnings;
  RestFrame frame;
  bool upper_body_only = false;
};

StructureMap map_by_structure(const SkeletonInput& skeleton, const std::string& what);

// The rest frame of a skeleton whose SMPL joints are given (`bones`: per SMPL joint, a joint
// name or ""), e.g. from a map file. Throws dancelm::Error naming `what` when the mapped joints
// do not tell up from forward.
RestFrame rest_frame_of(const SkeletonInput& skeleton, const std::vector<std::string>& bones,
                        const std::string& what);

}  // namespace dancelm
