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
#pragma once
#include <string>
#include <vector>

#include "clip.h"
#include "rotation.h"
#include "skeleton.h"

namespace dancelm {

struct RigSkeleton {
  std::vector<std::string> names;
  std::vector<int> parents;             // -1 for the root; parents[j] < j
  std::vector<Vec3> rest_positions;     // world, rig units and axes
  std::vector<Mat3> rest_orientations;  // world orientation of each joint's rest frame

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

struct SmplJointMap {
  // For each of the 24 SMPL joints (SMPL order), the rig joint that drives it, or "".
  std::vector<std::string> rig_joints = std::vector<std::string>(kSmplJointCount);
  Mat3 axis_conversion = Mat3::Identity();  // rig world axes -> SMPL world axes
  double unit_scale = 1.0;                  // metres per rig unit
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

 private:
  void validate_motion(const RigMotion& motion) const;
  RigSkeleton rig_;
  SmplJointMap map_;
  std::string what_;
  std::vector<int> rig_index_;   // per SMPL joint
  std::vector<Mat3> alignment_;  // per SMPL joint
};

}  // namespace dancelm
