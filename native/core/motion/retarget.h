// Retargeting: one mechanism that maps the motion of any skeleton (a BVH file's, a Blender
// rig's) onto the SMPL skeleton of a Clip, and a Clip back onto that skeleton.
//
// The source ("rig") is described by its joints' rest world positions and rest world
// orientations (identity for BVH; a Blender bone's rest matrix otherwise). Its motion is a
// root position plus, per joint, a local rotation relative to the rest frame (Blender's
// pose-bone convention):
//     G_j = G_parent * (Rest_parent^-1 * Rest_j) * L_j      (for BVH: G_j = G_parent * L_j)
// A joint map names the rig joint that drives each SMPL joint (or none); an axis
// conversion turns rig world axes into SMPL's (Y up, facing +Z, left +X); a unit scale
// turns rig units into metres.
//
// To SMPL, per mapped SMPL joint j driven by rig joint s:
//     G_smpl_j = C * (G_s * Rest_s^-1) * C^-1 * Q_j
// where C is the axis conversion and Q_j the rest alignment: the rotation that takes
// SMPL's rest bone direction(s) at j onto the rig's rest bone direction(s) between the
// same mapped joints, so a rig whose arms hang in an A-pose, or whose legs are not along
// the axes, moves SMPL's bones along the rig's bones instead of copying angles. Unmapped
// SMPL joints keep local identity; local rotations are then G_parent^-1 * G. The Clip's
// translation is the world position of the rig joint mapped to the pelvis.
//
// Rigs that are not shaped like SMPL (see SmplJointMap's optional fields):
// - position joints: a control rig's rotation control may sit elsewhere than the joint it
//   turns (Rigify's torso pivots in the belly); the rest alignment, the root placement and
//   the leg length then use the position joint's rest head instead.
// - chains: several rig bones share one SMPL joint's rotation (a neck of two bones, twist
//   bones). from_smpl gives the chain's first bone the swing and spreads the twist about the
//   chain's axis evenly (kTwist: bone directions stay exact), or spreads the whole rotation
//   (kBend: a smoother curve, the chord direction bends by a fraction of it); the chain's
//   last bone always ends at the SMPL joint's full rotation, and to_smpl reads it from there.
// - SMPL joints the rig lacks: to_smpl leaves them at local identity; from_smpl folds the
//   bend of a skipped joint into the mapped joint above it when that joint has a single
//   mapped joint below (a spine of two bones), so the rig's bone still points where SMPL's
//   chain does.
// - joints with no mapped joint below (hands, head, feet, a wrist without a hand): with
//   rest bone directions given, their alignment starts from the mapped parent's and swings
//   SMPL's bone direction onto the rig bone's own.
// - root motion: optionally scaled by the rig's leg length relative to SMPL's (a rig with
//   longer legs takes longer strides), and optionally kept in place horizontally.
#pragma once
#include <string>
#include <vector>

#include "motion/clip.h"
#include "motion/rotation.h"
#include "motion/skeleton.h"

namespace dancelm {

struct RigSkeleton {
  std::vector<std::string> names;
  std::vector<int> parents;             // -1 for the root; parents[j] < j
  std::vector<Vec3> rest_positions;     // world, rig units and axes
  std::vector<Mat3> rest_orientations;  // world orientation of each joint's rest frame
  // Optional (empty: unknown, as for BVH): each joint's rest bone direction in world axes,
  // e.g. a Blender bone's head -> tail. Aligns joints that have no mapped joint below them.
  std::vector<Vec3> rest_directions;

  int size() const { return static_cast<int>(names.size()); }
  int find(const std::string& name) const;
  // Throws dancelm::Error naming `what` when sizes disagree, a parent follows its child,
  // names repeat, values are not finite or a rest orientation is not a rotation.
  void validate(const std::string& what) const;
};

// A rig skeleton whose rest frames are the world axes (BVH): rest positions from the
// skeleton's offsets, identity orientations.
RigSkeleton rig_from_skeleton(const Skeleton& skeleton);

struct RigMotion {
  double fps = 30.0;
  std::vector<Vec3> root_positions;   // T: world position of the rig's root joint
  std::vector<Mat3> local_rotations;  // T * joints, frame-major, relative to the rest frame

  int frames() const { return static_cast<int>(root_positions.size()); }
};

// How a chain of rig bones shares one SMPL joint's rotation (see the notes at the top).
enum class ChainMode { kTwist, kBend };

struct SmplJointMap {
  // For each of the 24 SMPL joints (SMPL order), the rig joint that drives it, or "".
  std::vector<std::string> rig_joints = std::vector<std::string>(kSmplJointCount);
  // Optional per SMPL joint: the rig joint whose rest head marks the SMPL joint's place when
  // it is not the driving joint's ("": the driving joint itself).
  std::vector<std::string> position_joints = std::vector<std::string>(kSmplJointCount);
  // Optional per SMPL joint: further rig joints sharing its rotation, in order down the
  // hierarchy below rig_joints[j], and how they share it.
  std::vector<std::vector<std::string>> chains =
      std::vector<std::vector<std::string>>(kSmplJointCount);
  std::vector<ChainMode> chain_modes = std::vector<ChainMode>(kSmplJointCount, ChainMode::kTwist);
  Mat3 axis_conversion = Mat3::Identity();  // rig world axes -> SMPL world axes
  double unit_scale = 1.0;                  // metres per rig unit
  // Root translation in SMPL space = rig translation / (rig leg length / SMPL leg length),
  // both ways (needs both legs' hip, knee and ankle mapped, or one leg's).
  bool scale_root_by_legs = false;
  // from_smpl: the pelvis keeps its rest place horizontally; only its height moves.
  bool in_place = false;
  // Optional: rig joints that move as if parented to another rig joint (rig joint -> the
  // joint it follows), for bones a constraint makes copy another's transform (a generated
  // Rigify rig's ORG-shoulder.L copies the shoulder.L control, so the arm hangs from it).
  std::vector<std::pair<std::string, std::string>> parent_overrides;
};

// Axis conversion for Blender's convention (Z up, a character faces -Y, its left is +X).
Mat3 blender_to_smpl_axes();

class Retarget {
 public:
  // Validates the rig and the map (names exist, the pelvis is mapped, no rig joint drives
  // two SMPL joints, the rotation is proper, the scale positive) and computes the rest
  // alignment. `what` names the rig in error messages.
  Retarget(RigSkeleton rig, SmplJointMap map, const std::string& what);

  Clip to_smpl(const RigMotion& motion) const;
  // The inverse: each mapped rig joint gets the world rotation that to_smpl would turn into
  // the Clip's; unmapped rig joints keep local identity; the root is placed so that the
  // rig joint mapped to the pelvis lands at the Clip's translation.
  RigMotion from_smpl(const Clip& clip) const;

  // The rig's own forward kinematics at one frame (world orientations and positions, rig
  // units and axes).
  WorldPose rig_pose(const RigMotion& motion, int frame) const;

  const RigSkeleton& rig() const { return rig_; }
  const SmplJointMap& map() const { return map_; }
  // Rig joint index driving SMPL joint j, or -1.
  int rig_joint(int smpl_joint) const { return rig_index_[smpl_joint]; }
  // Rest alignment Q_j of SMPL joint j (identity for unmapped joints).
  const Mat3& alignment(int smpl_joint) const { return alignment_[smpl_joint]; }
  std::vector<std::string> mapped_smpl_joints() const;
  // SMPL joints no rig joint drives, in SMPL order.
  std::vector<std::string> unmapped_smpl_joints() const;
  // Mapped SMPL joints whose skipped (unmapped) joints below are folded into them.
  std::vector<std::string> folded_smpl_joints() const;
  // Rig joint whose head is SMPL joint j's place (the driving joint unless a position joint
  // is given), or -1.
  int position_joint(int smpl_joint) const { return position_index_[smpl_joint]; }
  // Rig joints of SMPL joint j's chain after the driving joint (empty: none).
  const std::vector<int>& chain(int smpl_joint) const { return chain_index_[smpl_joint]; }
  // Rig leg length / SMPL leg length when scale_root_by_legs, else 1.
  double root_scale() const { return root_scale_; }

 private:
  void validate_motion(const RigMotion& motion) const;
  void resolve_joints();
  void compute_alignment();
  void compute_root_scale();
  void apply_parent_overrides();
  // The rig joint whose rotation to_smpl reads for SMPL joint j (its chain's last bone).
  int chain_end(int smpl_joint) const;
  RigSkeleton rig_;
  SmplJointMap map_;
  std::string what_;
  std::vector<int> rig_index_;                 // per SMPL joint
  std::vector<int> position_index_;            // per SMPL joint
  std::vector<std::vector<int>> chain_index_;  // per SMPL joint
  std::vector<Vec3> chain_axis_;               // per SMPL joint: rest chain axis (rig axes)
  std::vector<Mat3> alignment_;                // per SMPL joint
  std::vector<int> fold_target_;  // per SMPL joint: the mapped joint below a skipped one, or -1
  std::vector<Vec3> fold_rest_;   // per SMPL joint: SMPL's rest direction onto it
  double root_scale_ = 1.0;
  std::vector<int> order_;  // rig joints, parents (after overrides) before children
};

}  // namespace dancelm
