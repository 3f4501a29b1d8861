// Retargeting between any rig and SMPL (see retarget.h for the conventions and formulas).
#include "motion/retarget.h"

#include <cmath>
#include <map>

#include "base/error.h"

namespace dancelm {
namespace {

bool finite(const Vec3& v) { return v.allFinite(); }

bool is_rotation(const Mat3& r, double tolerance) {
  return r.allFinite() &&
         (r.transpose() * r - Mat3::Identity()).cwiseAbs().maxCoeff() < tolerance &&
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

// SMPL's bone direction at a joint with no mapped joint below: towards its first child
// (its primary one for the pelvis and spine3), and for SMPL's own leaves the direction a
// bone there has in a Blender rig of SMPL (smpl_rig.py): the head up, the feet forward,
// the hands out along the T-pose arm (so an SMPL rig maps onto SMPL with no correction).
Vec3 smpl_leaf_direction(int joint) {
  const Skeleton& smpl = smpl_skeleton();
  const std::vector<Vec3> rest = smpl.rest_positions();
  const std::string& name = smpl.names[joint];
  if (name == "head") return Vec3::UnitY();
  if (name == "left_foot" || name == "right_foot") return Vec3::UnitZ();
  if (name == "left_hand") return Vec3::UnitX();
  if (name == "right_hand") return -Vec3::UnitX();
  const std::vector<int> children = smpl.children(joint);
  if (!children.empty()) {
    const int child = primary_child(joint) >= 0 ? primary_child(joint) : children[0];
    return (rest[child] - rest[joint]).normalized();
  }
  const int parent = smpl.parents[joint];
  return (rest[joint] - rest[parent]).normalized();
}

// Swing-twist split of a rotation about a unit axis: rotation = swing * twist, twist about
// the axis. A half turn about a perpendicular axis has no twist.
void split_twist(const Quat& q, const Vec3& axis, Quat* swing, Quat* twist) {
  const Vec3 along = q.vec().dot(axis) * axis;
  Quat t(q.w(), along.x(), along.y(), along.z());
  if (t.norm() < 1e-12) {
    t = Quat::Identity();
  } else {
    t.normalize();
    if (t.w() < 0) t.coeffs() *= -1.0;
  }
  *twist = t;
  *swing = q * t.conjugate();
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
    throw Error(what + ": rig has " + std::to_string(n) + " names but " +
                std::to_string(parents.size()) + " parents, " +
                std::to_string(rest_positions.size()) + " rest positions and " +
                std::to_string(rest_orientations.size()) + " rest orientations");
  std::map<std::string, int> seen;
  for (size_t j = 0; j < n; ++j) {
    if (names[j].empty())
      throw Error(what + ": rig joint " + std::to_string(j) + " has an empty name");
    if (!seen.emplace(names[j], static_cast<int>(j)).second)
      throw Error(what + ": rig joint name '" + names[j] + "' appears twice");
    if (parents[j] >= static_cast<int>(j) || parents[j] < -1 || (j == 0) != (parents[j] == -1))
      throw Error(
          what + ": rig joint '" + names[j] + "' has parent " + std::to_string(parents[j]) +
          " (expected the root first with parent -1, and every other parent before its child)");
    if (!finite(rest_positions[j]))
      throw Error(what + ": rest position of rig joint '" + names[j] + "' is not finite");
    if (!is_rotation(rest_orientations[j], 1e-5))
      throw Error(what + ": rest orientation of rig joint '" + names[j] +
                  "' is not a rotation matrix");
  }
  if (!rest_directions.empty()) {
    if (rest_directions.size() != n)
      throw Error(what + ": rig has " + std::to_string(n) + " joints but " +
                  std::to_string(rest_directions.size()) + " rest directions");
    for (size_t j = 0; j < n; ++j)
      if (!finite(rest_directions[j]) || rest_directions[j].norm() < 1e-12)
        throw Error(what + ": rest direction of rig joint '" + names[j] +
                    "' is not a finite non-zero vector");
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
  c << 1, 0, 0, 0, 0, 1, 0, -1, 0;
  return c;
}

Retarget::Retarget(RigSkeleton rig, SmplJointMap map, const std::string& what)
    : rig_(std::move(rig)), map_(std::move(map)), what_(what) {
  rig_.validate(what_);
  if (map_.rig_joints.size() != static_cast<size_t>(kSmplJointCount))
    throw Error(what_ + ": the joint map has " + std::to_string(map_.rig_joints.size()) +
                " entries, expected one per SMPL joint (24)");
  if (map_.position_joints.size() != static_cast<size_t>(kSmplJointCount) ||
      map_.chains.size() != static_cast<size_t>(kSmplJointCount) ||
      map_.chain_modes.size() != static_cast<size_t>(kSmplJointCount))
    throw Error(what_ +
                ": position joints, chains and chain modes need one entry per SMPL joint (24)");
  if (!is_rotation(map_.axis_conversion, 1e-6))
    throw Error(what_ + ": the axis conversion is not a proper rotation matrix");
  if (!(map_.unit_scale > 0.0) || !std::isfinite(map_.unit_scale))
    throw Error(what_ + ": the unit scale must be positive and finite");
  apply_parent_overrides();
  resolve_joints();
  compute_alignment();
  compute_root_scale();
}

void Retarget::apply_parent_overrides() {
  for (const auto& [joint, parent] : map_.parent_overrides) {
    const int j = rig_.find(joint), p = rig_.find(parent);
    if (j < 0)
      throw Error(what_ + ": parent override for '" + joint + "', which the rig does not have");
    if (p < 0)
      throw Error(what_ + ": parent override of '" + joint + "' names '" + parent +
                  "', which the rig does not have");
    if (j == 0) throw Error(what_ + ": the rig's root '" + joint + "' cannot follow another joint");
    for (int k = p; k >= 0; k = rig_.parents[k])
      if (k == j)
        throw Error(what_ + ": parent override of '" + joint + "' onto '" + parent +
                    "' makes a loop");
    rig_.parents[j] = p;
  }
  // Evaluation order: depth first from the root, so parents come before children also when
  // an override points at a joint that the rig lists later.
  std::vector<std::vector<int>> children(rig_.size());
  for (int j = 1; j < rig_.size(); ++j) children[rig_.parents[j]].push_back(j);
  order_.clear();
  std::vector<int> stack{0};
  while (!stack.empty()) {
    const int j = stack.back();
    stack.pop_back();
    order_.push_back(j);
    for (auto it = children[j].rbegin(); it != children[j].rend(); ++it) stack.push_back(*it);
  }
}

void Retarget::resolve_joints() {
  const Skeleton& smpl = smpl_skeleton();
  rig_index_.assign(kSmplJointCount, -1);
  position_index_.assign(kSmplJointCount, -1);
  chain_index_.assign(kSmplJointCount, {});
  chain_axis_.assign(kSmplJointCount, Vec3::Zero());
  std::map<int, std::string> driven_by;  // rig joint -> what rotates it, for messages
  auto claim = [&](int s, const std::string& role) {
    auto [it, fresh] = driven_by.emplace(s, role);
    if (!fresh)
      throw Error(what_ + ": rig joint '" + rig_.names[s] + "' is mapped to both " + it->second +
                  " and " + role);
  };
  auto is_below = [&](int joint, int ancestor) {
    for (int k = rig_.parents[joint]; k >= 0; k = rig_.parents[k])
      if (k == ancestor) return true;
    return false;
  };
  for (int j = 0; j < kSmplJointCount; ++j) {
    const std::string& name = map_.rig_joints[j];
    const std::string label = "SMPL '" + smpl.names[j] + "'";
    if (name.empty()) {
      if (!map_.position_joints[j].empty() || !map_.chains[j].empty())
        throw Error(what_ + ": " + label +
                    " has a position joint or chain but no driving rig joint");
      continue;
    }
    const int s = rig_.find(name);
    if (s < 0)
      throw Error(what_ + ": " + label + " is mapped to '" + name +
                  "', which the rig does not have");
    claim(s, label);
    rig_index_[j] = s;
    position_index_[j] = s;
    if (!map_.position_joints[j].empty()) {
      const int p = rig_.find(map_.position_joints[j]);
      if (p < 0)
        throw Error(what_ + ": the position joint of " + label + ", '" + map_.position_joints[j] +
                    "', is not in the rig");
      position_index_[j] = p;
    }
    int previous = s;
    for (const std::string& link : map_.chains[j]) {
      const int c = rig_.find(link);
      if (c < 0)
        throw Error(what_ + ": the chain of " + label + " names '" + link +
                    "', which the rig does not have");
      if (!is_below(c, previous))
        throw Error(what_ + ": the chain of " + label + ": '" + link + "' is not below '" +
                    rig_.names[previous] +
                    "' (a chain runs down the hierarchy from the driving joint)");
      claim(c, "the chain of " + label);
      chain_index_[j].push_back(c);
      previous = c;
    }
    if (!chain_index_[j].empty()) {
      const Vec3 axis = rig_.rest_positions[chain_index_[j].back()] - rig_.rest_positions[s];
      chain_axis_[j] = axis.norm() > 1e-12 ? Vec3(axis.normalized()) : Vec3::Zero();
    }
  }
  if (rig_index_[0] < 0)
    throw Error(what_ +
                ": the joint map must map SMPL's 'pelvis' (it carries the root translation)");
}

void Retarget::compute_alignment() {
  // Rest alignment. Directions are compared in SMPL's axes; rig joints at the same place
  // (zero-length bones, common in BVH) give no direction, so the search continues to the
  // next mapped joints below them.
  const Skeleton& smpl = smpl_skeleton();
  const auto& positions = rig_.rest_positions;
  double size = 0.0;
  for (const Vec3& p : positions) size = std::max(size, (p - positions[0]).norm());
  const double min_length = 1e-6 * std::max(size, 1e-12);
  const std::vector<Vec3> smpl_rest = smpl.rest_positions();
  alignment_.assign(kSmplJointCount, Mat3::Identity());
  fold_target_.assign(kSmplJointCount, -1);
  fold_rest_.assign(kSmplJointCount, Vec3::Zero());
  std::vector<int> leaves;  // mapped joints with nothing mapped below: aligned after their parents
  for (int j = 0; j < kSmplJointCount; ++j) {
    const int s = position_index_[j];
    if (s < 0) continue;
    std::vector<int> targets;
    bool skipped_unmapped = false, skipped_mapped = false;
    std::vector<int> pending = smpl.children(j);
    while (!pending.empty()) {
      const int c = pending.back();
      pending.pop_back();
      const int sc = position_index_[c];
      if (sc >= 0 && (positions[sc] - positions[s]).norm() > min_length) {
        targets.push_back(c);
      } else {
        (sc >= 0 ? skipped_mapped : skipped_unmapped) = true;
        for (int g : smpl.children(c)) pending.push_back(g);
      }
    }
    if (targets.empty()) {
      leaves.push_back(j);
      continue;
    }
    // A single mapped joint below, reached past unmapped SMPL joints only: from_smpl folds
    // their bend into this joint (see from_smpl).
    if (targets.size() == 1 && skipped_unmapped && !skipped_mapped) {
      fold_target_[j] = targets[0];
      fold_rest_[j] = (smpl_rest[targets[0]] - smpl_rest[j]).normalized();
    }
    std::vector<Vec3> from, to;  // unit directions: SMPL's rest, the rig's rest (SMPL axes)
    int primary = -1;
    const int primary_branch = primary_child(j);
    int in_branch = 0;
    for (int k : targets) {
      const Vec3 v = smpl_rest[k] - smpl_rest[j];
      const Vec3 u = map_.axis_conversion * (positions[position_index_[k]] - positions[s]);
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
      alignment_[j] =
          Eigen::AngleAxisd(best_twist(axis, side_from, side_to), axis).toRotationMatrix() * swing;
    } else {
      alignment_[j] = best_fit_rotation(from, to);
    }
  }
  // Joints with nothing mapped below. Without bone directions (BVH) they keep the identity
  // (the rig's rest frame is SMPL's). With them, start from the nearest mapped ancestor's
  // alignment (so a hand keeps its forearm's correction for an A-pose) and swing SMPL's bone
  // direction there onto the rig bone's own.
  if (rig_.rest_directions.empty()) return;
  for (int j : leaves) {
    int a = smpl.parents[j];
    while (a >= 0 && rig_index_[a] < 0) a = smpl.parents[a];
    const Mat3 start = a >= 0 ? alignment_[a] : Mat3::Identity();
    const Vec3 v = start * smpl_leaf_direction(j);
    const Vec3 u = map_.axis_conversion * rig_.rest_directions[position_index_[j]];
    alignment_[j] = minimal_rotation(v, u.normalized()) * start;
  }
}

void Retarget::compute_root_scale() {
  root_scale_ = 1.0;
  if (!map_.scale_root_by_legs) return;
  const Skeleton& smpl = smpl_skeleton();
  const std::vector<Vec3> smpl_rest = smpl.rest_positions();
  double rig_leg = 0.0, smpl_leg = 0.0;
  int legs = 0;
  for (const char* side : {"left", "right"}) {
    const int hip = smpl.find(std::string(side) + "_hip"),
              knee = smpl.find(std::string(side) + "_knee"),
              ankle = smpl.find(std::string(side) + "_ankle");
    const int h = position_index_[hip], k = position_index_[knee], a = position_index_[ankle];
    if (h < 0 || k < 0 || a < 0) continue;
    rig_leg += (rig_.rest_positions[k] - rig_.rest_positions[h]).norm() +
               (rig_.rest_positions[a] - rig_.rest_positions[k]).norm();
    smpl_leg +=
        (smpl_rest[knee] - smpl_rest[hip]).norm() + (smpl_rest[ankle] - smpl_rest[knee]).norm();
    ++legs;
  }
  if (legs == 0)
    throw Error(what_ +
                ": scaling the root by leg length needs a leg's hip, knee and ankle mapped");
  const double ratio = map_.unit_scale * rig_leg / smpl_leg;
  if (!(ratio > 1e-6) || !std::isfinite(ratio))
    throw Error(what_ + ": the rig's legs have no length at rest");
  root_scale_ = ratio;
}

int Retarget::chain_end(int smpl_joint) const {
  const auto& chain = chain_index_[smpl_joint];
  return chain.empty() ? rig_index_[smpl_joint] : chain.back();
}

std::vector<std::string> Retarget::mapped_smpl_joints() const {
  std::vector<std::string> names;
  for (int j = 0; j < kSmplJointCount; ++j)
    if (rig_index_[j] >= 0) names.push_back(smpl_skeleton().names[j]);
  return names;
}

std::vector<std::string> Retarget::unmapped_smpl_joints() const {
  std::vector<std::string> names;
  for (int j = 0; j < kSmplJointCount; ++j)
    if (rig_index_[j] < 0) names.push_back(smpl_skeleton().names[j]);
  return names;
}

std::vector<std::string> Retarget::folded_smpl_joints() const {
  std::vector<std::string> names;
  for (int j = 0; j < kSmplJointCount; ++j)
    if (fold_target_[j] >= 0) names.push_back(smpl_skeleton().names[j]);
  return names;
}

void Retarget::validate_motion(const RigMotion& motion) const {
  const size_t joints = static_cast<size_t>(rig_.size());
  if (!(motion.fps > 0.0) || !std::isfinite(motion.fps))
    throw Error(what_ + ": motion fps must be positive and finite");
  if (motion.local_rotations.size() != motion.root_positions.size() * joints)
    throw Error(what_ + ": motion has " + std::to_string(motion.local_rotations.size()) +
                " local rotations for " + std::to_string(motion.frames()) + " frames of " +
                std::to_string(joints) + " joints");
  for (int t = 0; t < motion.frames(); ++t) {
    if (!finite(motion.root_positions[t]))
      throw Error(what_ + ": root position at frame " + std::to_string(t) + " is not finite");
    for (size_t j = 0; j < joints; ++j)
      if (!motion.local_rotations[t * joints + j].allFinite())
        throw Error(what_ + ": rotation of rig joint '" + rig_.names[j] + "' at frame " +
                    std::to_string(t) + " is not finite");
  }
}

WorldPose Retarget::rig_pose(const RigMotion& motion, int frame) const {
  const int joints = rig_.size();
  if (frame < 0 || frame >= motion.frames())
    throw Error(what_ + ": frame " + std::to_string(frame) + " out of range");
  WorldPose pose;
  pose.rotations.resize(joints);
  pose.positions.resize(joints);
  const Mat3* local = motion.local_rotations.data() + static_cast<size_t>(frame) * joints;
  for (int j : order_) {
    const int p = rig_.parents[j];
    if (p < 0) {
      pose.rotations[j] = rig_.rest_orientations[j] * local[j];
      pose.positions[j] = motion.root_positions[frame];
    } else {
      // The parent's delta from its rest frame carries the child's rest frame and offset.
      const Mat3 parent_delta = pose.rotations[p] * rig_.rest_orientations[p].transpose();
      pose.rotations[j] = parent_delta * rig_.rest_orientations[j] * local[j];
      pose.positions[j] =
          pose.positions[p] + parent_delta * (rig_.rest_positions[j] - rig_.rest_positions[p]);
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
      const int s = rig_index_[j] >= 0 ? chain_end(j) : -1;
      const int p = smpl.parents[j];
      if (s >= 0) {
        world[j] = c * (pose.rotations[s] * rig_.rest_orientations[s].transpose()) * c.transpose() *
                   alignment_[j];
      } else {
        world[j] = world[p];  // unmapped: local identity
      }
      clip.rotation(t, j) =
          matrix_to_axis_angle(p < 0 ? world[j] : Mat3(world[p].transpose() * world[j]));
    }
    clip.trans[t] = (map_.unit_scale / root_scale_) * (c * pose.positions[position_index_[0]]);
  }
  return clip;
}

RigMotion Retarget::from_smpl(const Clip& clip) const {
  validate_clip(clip, what_);
  const Skeleton& smpl = smpl_skeleton();
  const Mat3& c = map_.axis_conversion;
  const int joints = rig_.size();
  // What each rig joint is: the driving joint (link 0) or link n of an SMPL joint's chain.
  std::vector<int> smpl_of(joints, -1), link_of(joints, -1);
  bool any_fold = false;
  for (int j = 0; j < kSmplJointCount; ++j) {
    if (rig_index_[j] < 0) continue;
    smpl_of[rig_index_[j]] = j;
    link_of[rig_index_[j]] = 0;
    for (size_t n = 0; n < chain_index_[j].size(); ++n) {
      smpl_of[chain_index_[j][n]] = j;
      link_of[chain_index_[j][n]] = static_cast<int>(n) + 1;
    }
    any_fold = any_fold || fold_target_[j] >= 0;
  }
  Vec3 rest_place = map_.unit_scale * (c * rig_.rest_positions[position_index_[0]]);

  RigMotion motion;
  motion.fps = clip.fps;
  motion.root_positions.resize(clip.frames());
  motion.local_rotations.resize(static_cast<size_t>(clip.frames()) * joints);
  std::vector<Mat3> smpl_local(kSmplJointCount), smpl_world(kSmplJointCount),
      delta(kSmplJointCount), chain_parent(kSmplJointCount), world(joints);
  std::vector<Quat> chain_swing(kSmplJointCount), chain_twist(kSmplJointCount),
      chain_whole(kSmplJointCount);
  std::vector<Vec3> positions(joints);
  for (int t = 0; t < clip.frames(); ++t) {
    for (int j = 0; j < kSmplJointCount; ++j) {
      smpl_local[j] = axis_angle_to_matrix(clip.rotation(t, j));
      smpl_world[j] =
          smpl.parents[j] < 0 ? smpl_local[j] : Mat3(smpl_world[smpl.parents[j]] * smpl_local[j]);
    }
    std::vector<Vec3> smpl_positions;
    if (any_fold) smpl_positions = forward_kinematics(smpl, Vec3::Zero(), smpl_local).positions;
    // The world delta (rig axes) each mapped SMPL joint gives its rig bones.
    for (int j = 0; j < kSmplJointCount; ++j) {
      if (rig_index_[j] < 0) continue;
      Mat3 w = smpl_world[j];
      if (fold_target_[j] >= 0) {
        // Turn the bone so that it points where SMPL's chain through the skipped joints does.
        const Vec3 chord = smpl_positions[fold_target_[j]] - smpl_positions[j];
        if (chord.norm() > 1e-12) w = minimal_rotation(w * fold_rest_[j], chord.normalized()) * w;
      }
      delta[j] = c.transpose() * (w * alignment_[j].transpose()) * c;
    }
    Mat3* local = motion.local_rotations.data() + static_cast<size_t>(t) * joints;
    for (int s : order_) {
      const int p = rig_.parents[s];
      const Mat3 parent_delta =
          p < 0 ? Mat3::Identity() : Mat3(world[p] * rig_.rest_orientations[p].transpose());
      const Mat3 at_rest = parent_delta * rig_.rest_orientations[s];  // world with local identity
      const int j = smpl_of[s];
      if (j < 0) {
        world[s] = at_rest;
        local[s] = Mat3::Identity();
      } else {
        Mat3 d = delta[j];
        const auto& chain = chain_index_[j];
        if (!chain.empty()) {
          if (link_of[s] == 0) {
            chain_parent[j] = parent_delta;
            Quat q(Mat3(parent_delta.transpose() * delta[j]));
            q.normalize();
            if (q.w() < 0) q.coeffs() *= -1.0;
            chain_whole[j] = q;
            split_twist(q, chain_axis_[j], &chain_swing[j], &chain_twist[j]);
          }
          const double share =
              static_cast<double>(link_of[s] + 1) / static_cast<double>(chain.size() + 1);
          const Quat part =
              map_.chain_modes[j] == ChainMode::kBend || chain_axis_[j].isZero()
                  ? Quat::Identity().slerp(share, chain_whole[j])
                  : Quat(chain_swing[j] * Quat::Identity().slerp(share, chain_twist[j]));
          d = link_of[s] == static_cast<int>(chain.size())
                  ? delta[j]
                  : Mat3(chain_parent[j] * part.toRotationMatrix());
        }
        world[s] = d * rig_.rest_orientations[s];
        local[s] = at_rest.transpose() * world[s];
      }
      positions[s] = p < 0 ? Vec3::Zero()
                           : Vec3(positions[p] +
                                  parent_delta * (rig_.rest_positions[s] - rig_.rest_positions[p]));
    }
    // Place the root so that the pelvis's rig joint lands on the (scaled) translation.
    Vec3 place = root_scale_ * clip.trans[t];
    if (map_.in_place) {
      place.x() = rest_place.x();
      place.z() = rest_place.z();
    }
    const Vec3 target = c.transpose() * place / map_.unit_scale;
    motion.root_positions[t] = target - positions[position_index_[0]];
  }
  return motion;
}

}  // namespace dancelm
