// A skeleton: joint names, parents (each before its children) and rest offsets from the
// parent. Rest-pose local frames are aligned with the world axes (as in BVH and SMPL), so
// a pose is a set of local rotations, one per joint.
#pragma once
#include <string>
#include <vector>

#include "motion/rotation.h"

namespace dancelm {

struct Skeleton {
  std::vector<std::string> names;
  std::vector<int> parents;   // -1 for the root; parents[j] < j
  std::vector<Vec3> offsets;  // rest offset from the parent, in the skeleton's units

  int size() const { return static_cast<int>(names.size()); }
  // Index of a joint, or -1.
  int find(const std::string& name) const;
  // Index of a joint; throws dancelm::Error naming the joint and `what` when absent.
  int index(const std::string& name, const std::string& what = "skeleton") const;
  std::vector<int> children(int joint) const;
  // Throws dancelm::Error when names/parents/offsets disagree or a parent follows its child.
  void validate(const std::string& what) const;
  // World positions of the joints at rest (root at the origin).
  std::vector<Vec3> rest_positions() const;
};

struct WorldPose {
  std::vector<Mat3> rotations;  // world orientation of each joint's frame
  std::vector<Vec3> positions;  // world position of each joint
};

// Forward kinematics: root at `root_position`, `local` has one rotation per joint.
WorldPose forward_kinematics(const Skeleton& skeleton, const Vec3& root_position,
                             const std::vector<Mat3>& local);

// SMPL: 24 joints, names as in smplx, neutral-body offsets in metres (Y up, facing +Z,
// the body's left is +X).
constexpr int kSmplJointCount = 24;
const Skeleton& smpl_skeleton();
// Index of an SMPL joint name; throws dancelm::Error listing the valid names when unknown.
int smpl_joint_index(const std::string& name);

}  // namespace dancelm
