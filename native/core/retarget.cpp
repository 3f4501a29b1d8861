// Retargeting between any rig and SMPL (see retarget.h for the conventions and formulas).
#include "retarget.h"

#include <cmath>
#include <map>

#include "error.h"

namespace dancelm {
namespace {

bool finite(const Vec3& v) { return v.allFinite(); }

bool is_rotation(const Mat3& r, double tolerance) {
  return r.allFinite() && (r.transpose() * r - Mat3::Identity()).cwiseAbs().maxCoeff() < tolerance &&
         r.determinant() > 0.0;
}

// SMPL's two branching joints each have one child on the body's mid-line that continues
// the chain (the spine for the pelvis, the neck for spine3). Rest alignment matches that
// direction exactly and fits only the rotation about it to the side children (hips,
// collars): skeletons disagree about where the hips and collars sit relative to the spine
// (CMU's hips are forward of its hip joint centre, SMPL's behind), and an unweighted
// best fit over all children turns that difference of proportions into a tilt of the
// pelvis or chest of 20 degrees or so.
int primary_child(int smpl_joint) {
  const Skeleton& smpl = smpl_skeleton();
  const std::string& name = smpl.names[smpl_joint];
  if (name == "pelvis") return smpl.find("spine1");
  if (name == "spine3") return smpl.find("neck");
  return -1;
}

bool in_subtree(const Skeleton& skeleton, int joint, int root) {
  for (int j = joint; j >= 0; j = skeleton.parents[j])
    if (j == root) return true;
  return false;
}

// Rotation about `axis` (unit) that best turns the directions `from` onto `to` (both
// already perpendicular-projected inside): least squares on the projections.
double best_twist(const Vec3& axis, const std::vector<Vec3>& from, const std::vector<Vec3>& to) {
  double sine = 0.0, cosine = 0.0;
  for (size_t n = 0; n < from.size(); ++n) {
    const Vec3 p = from[n] - from[n].dot(axis) * axis;
    const Vec3 q = to[n] - to[n].dot(axis) * axis;
    sine += axis.dot(p.cross(q));
    cosine += p.dot(q);
  }
  if (std::abs(sine) < 1e-15 && std::abs(cosine) < 1e-15) return 0.0;
  return std::atan2(sine, cosine);
}

}  // namespace

int RigSkeleton::find(const std::string& name) const {
  for (int j = 0; j < size(); ++j)
    if (names[j] == name) return j;
  return -1;
}

void RigSkeleton::validate(const std::string& what) const {
  const size_t n = names.size();
  if (n == 0) throw Error(what + ": the rig has no joints");
  if (parents.size() != n || rest_positions.size() != n || rest_orientations.size() != n)
    throw Error(what + ": rig has " + std::to_string(n) + " names but " + std::to_string(parents.size()) +
                " parents, " + std::to_string(rest_positions.size()) + " rest positions and " +
                std::to_string(rest_orientations.size()) + " rest orientations");
  std::map<std::string, int> seen;
  for (size_t j = 0; j < n; ++j) {
    if (names[j].empty()) throw Error(what + ": rig joint " + std::to_string(j) + " has an empty name");
    if (!seen.emplace(names[j], static_cast<int>(j)).second)
      throw Error(what + ": rig joint name '" + names[j] + "' appears twice");
    if (parents[j] >= static_cast<int>(j) || parents[j] < -1 || (j == 0) != (parents[j] == -1))
      throw Error(what + ": rig joint '" + names[j] + "' has parent " + std::to_string(parents[j]) +
                  " (expected the root first with parent -1, and every other parent before its child)");
    if (!finite(rest_positions[j]))
      throw Error(what + ": rest position of rig joint '" + names[j] + "' is not finite");
    if (!is_rotation(rest_orientations[j], 1e-5))
      throw Error(what + ": rest orientation of rig joint '" + names[j] + "' is not a rotation matrix");
  }
}

RigSkeleton rig_from_skeleton(const Skeleton& skeleton) {
  RigSkeleton rig;
  rig.names = skeleton.names;
  rig.parents = skeleton.parents;
  rig.rest_positions = skeleton.rest_positions();
  rig.rest_orientations.assign(skeleton.size(), Mat3::Identity());
  return rig;
}

Mat3 blender_to_smpl_axes() {
  // SMPL x = Blender x (the body's left), SMPL y = Blender z (up), SMPL z = -Blender y
  // (the way the body faces).
  Mat3 c;
  c << 1, 0, 0,
       0, 0, 1,
       0, -1, 0;
  return c;
}

Retarget::Retarget(RigSkeleton rig, SmplJointMap map, const std::string& what)
    : rig_(std::move(rig)), map_(std::move(map)), what_(what) {
  rig_.validate(what_);
  if (map_.rig_joints.size() != static_cast<size_t>(kSmplJointCount))
    throw Error(what_ + ": the joint map has " + std::to_string(map_.rig_joints.size()) +
                " entries, expected one per SMPL joint (24)");
  if (!is_rotation(map_.axis_conversion, 1e-6))
    throw Error(what_ + ": the axis conversion is not a proper rotation matrix");
  if (!(map_.unit_scale > 0.0) || !std::isfinite(map_.unit_scale))
    throw Error(what_ + ": the unit scale must be positive and finite");

  const Skeleton& smpl = smpl_skeleton();
  rig_index_.assign(kSmplJointCount, -1);
  std::map<int, int> driven_by;  // rig joint -> SMPL joint
  for (int j = 0; j < kSmplJointCount; ++j) {
    const std::string& name = map_.rig_joints[j];
    if (name.empty()) continue;
    const int s = rig_.find(name);
    if (s < 0) throw Error(what_ + ": SMPL joint '" + smpl.names[j] + "' is mapped to '" + name + "', which the rig does not have");
    auto [it, fresh] = driven_by.emplace(s, j);
    if (!fresh)
      throw Error(what_ + ": rig joint '" + name + "' is mapped to both SMPL '" + smpl.names[it->second] + "' and '" +
                  smpl.names[j] + "'");
    rig_index_[j] = s;
  }
  if (rig_index_[0] < 0) throw Error(what_ + ": the joint map must map SMPL's 'pelvis' (it carries the root translation)");

  // Rest alignment. Directions are compared in SMPL's axes; rig joints at the same place
  // (zero-length bones, common in BVH) give no direction, so the search continues to the
  // next mapped joints below them.
  double size = 0.0;
  for (const Vec3& p : rig_.rest_positions) size = std::max(size, (p - rig_.rest_positions[0]).norm());
  const double min_length = 1e-6 * std::max(size, 1e-12);
  const std::vector<Vec3> smpl_rest = smpl.rest_positions();
  alignment_.assign(kSmplJointCount, Mat3::Identity());
  for (int j = 0; j < kSmplJointCount; ++j) {
    const int s = rig_index_[j];
    if (s < 0) continue;
    std::vector<int> targets;
    std::vector<int> pending = smpl.children(j);
    while (!pending.empty()) {
      const int c = pending.back();
      pending.pop_back();
      const int sc = rig_index_[c];
      if (sc >= 0 && (rig_.rest_positions[sc] - rig_.rest_positions[s]).norm() > min_length) {
        targets.push_back(c);
      } else {
        for (int g : smpl.children(c)) pending.push_back(g);
      }
    }
    std::vector<Vec3> from, to;  // unit directions: SMPL's rest, the rig's rest (SMPL axes)
    int primary = -1;
    const int primary_branch = primary_child(j);
    int in_branch = 0;
    for (int k : targets) {
      const Vec3 v = smpl_rest[k] - smpl_rest[j];
      const Vec3 u = map_.axis_conversion * (rig_.rest_positions[rig_index_[k]] - rig_.rest_positions[s]);
      if (v.norm() < 1e-9) continue;
      if (primary_branch >= 0 && in_subtree(smpl, k, primary_branch)) {
        primary = static_cast<int>(from.size());
        ++in_branch;
      }
      from.push_back(v.normalized());
      to.push_back(u.normalized());
    }
    if (primary >= 0 && in_branch == 1 && from.size() > 1) {
      const Mat3 swing = minimal_rotation(from[primary], to[primary]);
      std::vector<Vec3> side_from, side_to;
      for (size_t n = 0; n < from.size(); ++n) {
        if (static_cast<int>(n) == primary) continue;
        side_from.push_back(swing * from[n]);
        side_to.push_back(to[n]);
      }
      const Vec3 axis = to[primary];
      alignment_[j] = Eigen::AngleAxisd(best_twist(axis, side_from, side_to), axis).toRotationMatrix() * swing;
    } else {
      alignment_[j] = best_fit_rotation(from, to);
    }
  }
}

std::vector<std::string> Retarget::mapped_smpl_joints() const {
  std::vector<std::string> names;
  for (int j = 0; j < kSmplJointCount; ++j)
    if (rig_index_[j] >= 0) names.push_back(smpl_skeleton().names[j]);
  return names;
}

void Retarget::validate_motion(const RigMotion& motion) const {
  const size_t joints = static_cast<size_t>(rig_.size());
  if (!(motion.fps > 0.0) || !std::isfinite(motion.fps)) throw Error(what_ + ": motion fps must be positive and finite");
  if (motion.local_rotations.size() != motion.root_positions.size() * joints)
    throw Error(what_ + ": motion has " + std::to_string(motion.local_rotations.size()) + " local rotations for " +
                std::to_string(motion.frames()) + " frames of " + std::to_string(joints) + " joints");
  for (int t = 0; t < motion.frames(); ++t) {
    if (!finite(motion.root_positions[t]))
      throw Error(what_ + ": root position at frame " + std::to_string(t) + " is not finite");
    for (size_t j = 0; j < joints; ++j)
      if (!motion.local_rotations[t * joints + j].allFinite())
        throw Error(what_ + ": rotation of rig joint '" + rig_.names[j] + "' at frame " + std::to_string(t) +
                    " is not finite");
  }
}

WorldPose Retarget::rig_pose(const RigMotion& motion, int frame) const {
  const int joints = rig_.size();
  if (frame < 0 || frame >= motion.frames()) throw Error(what_ + ": frame " + std::to_string(frame) + " out of range");
  WorldPose pose;
  pose.rotations.resize(joints);
  pose.positions.resize(joints);
  const Mat3* local = motion.local_rotations.data() + static_cast<size_t>(frame) * joints;
  for (int j = 0; j < joints; ++j) {
    const int p = rig_.parents[j];
    if (p < 0) {
      pose.rotations[j] = rig_.rest_orientations[j] * local[j];
      pose.positions[j] = motion.root_positions[frame];
    } else {
      // The parent's delta from its rest frame carries the child's rest frame and offset.
      const Mat3 parent_delta = pose.rotations[p] * rig_.rest_orientations[p].transpose();
      pose.rotations[j] = parent_delta * rig_.rest_orientations[j] * local[j];
      pose.positions[j] = pose.positions[p] + parent_delta * (rig_.rest_positions[j] - rig_.rest_positions[p]);
    }
  }
  return pose;
}

Clip Retarget::to_smpl(const RigMotion& motion) const {
  validate_motion(motion);
  const Skeleton& smpl = smpl_skeleton();
  const Mat3& c = map_.axis_conversion;
  Clip clip = Clip::at_rest(motion.frames(), motion.fps);
  std::vector<Mat3> world(kSmplJointCount);
  for (int t = 0; t < motion.frames(); ++t) {
    const WorldPose pose = rig_pose(motion, t);
    for (int j = 0; j < kSmplJointCount; ++j) {
      const int s = rig_index_[j];
      const int p = smpl.parents[j];
      if (s >= 0) {
        world[j] = c * (pose.rotations[s] * rig_.rest_orientations[s].transpose()) * c.transpose() * alignment_[j];
      } else {
        world[j] = world[p];  // unmapped: local identity
      }
      clip.rotation(t, j) = matrix_to_axis_angle(p < 0 ? world[j] : Mat3(world[p].transpose() * world[j]));
    }
    clip.trans[t] = map_.unit_scale * (c * pose.positions[rig_index_[0]]);
  }
  return clip;
}

RigMotion Retarget::from_smpl(const Clip& clip) const {
  validate_clip(clip, what_);
  const Skeleton& smpl = smpl_skeleton();
  const Mat3& c = map_.axis_conversion;
  const int joints = rig_.size();
  std::vector<int> smpl_of(joints, -1);
  for (int j = 0; j < kSmplJointCount; ++j)
    if (rig_index_[j] >= 0) smpl_of[rig_index_[j]] = j;

  RigMotion motion;
  motion.fps = clip.fps;
  motion.root_positions.resize(clip.frames());
  motion.local_rotations.resize(static_cast<size_t>(clip.frames()) * joints);
  std::vector<Mat3> smpl_world(kSmplJointCount), world(joints);
  std::vector<Vec3> positions(joints);
  for (int t = 0; t < clip.frames(); ++t) {
    for (int j = 0; j < kSmplJointCount; ++j) {
      const Mat3 local = axis_angle_to_matrix(clip.rotation(t, j));
      smpl_world[j] = smpl.parents[j] < 0 ? local : Mat3(smpl_world[smpl.parents[j]] * local);
    }
    Mat3* local = motion.local_rotations.data() + static_cast<size_t>(t) * joints;
    for (int s = 0; s < joints; ++s) {
      const int p = rig_.parents[s];
      const Mat3 parent_delta = p < 0 ? Mat3::Identity() : Mat3(world[p] * rig_.rest_orientations[p].transpose());
      const Mat3 at_rest = parent_delta * rig_.rest_orientations[s];  // world with local identity
      const int j = smpl_of[s];
      if (j >= 0) {
        world[s] = c.transpose() * (smpl_world[j] * alignment_[j].transpose()) * c * rig_.rest_orientations[s];
        local[s] = at_rest.transpose() * world[s];
      } else {
        world[s] = at_rest;
        local[s] = Mat3::Identity();
      }
      positions[s] = p < 0 ? Vec3::Zero() : Vec3(positions[p] + parent_delta * (rig_.rest_positions[s] - rig_.rest_positions[p]));
    }
    // Place the root so that the joint mapped to the pelvis lands on the translation.
    const Vec3 target = c.transpose() * clip.trans[t] / map_.unit_scale;
    motion.root_positions[t] = target - positions[rig_index_[0]];
  }
  return motion;
}

}  // namespace dancelm
