// Clip: the canonical motion every reader produces and every writer consumes
// (docs/FORMAT.md 1).
// fps; root translation (T,3) in metres; local joint rotations (T,24,3) as axis-angle in
// SMPL joint order and SMPL's frame (Y up, the body faces +Z at rest, its left is +X).
#pragma once
#include <string>
#include <vector>

#include "motion/rotation.h"
#include "motion/skeleton.h"

namespace dancelm {

struct Clip {
  double fps = 30.0;
  std::vector<Vec3> trans;      // T entries: root (pelvis) position, metres
  std::vector<Vec3> rotations;  // T * 24 entries, frame-major: rotations[t * 24 + j]

  int frames() const { return static_cast<int>(trans.size()); }
  Vec3& rotation(int frame, int joint) { return rotations[frame * kSmplJointCount + joint]; }
  const Vec3& rotation(int frame, int joint) const {
    return rotations[frame * kSmplJointCount + joint];
  }
  // Local rotation matrices of one frame.
  std::vector<Mat3> local_matrices(int frame) const;
  // Allocates T frames at rest.
  static Clip at_rest(int frames, double fps);
};

// Throws dancelm::Error naming `what` when fps is not positive and finite, the sizes
// disagree, or any value is NaN or infinite (naming frame and joint).
void validate_clip(const Clip& clip, const std::string& what);

// Resamples to `fps`: slerp for rotations, linear for translation. Frame 0 is kept; the
// last output frame is the last one that falls within the input's duration.
Clip resample(const Clip& clip, double fps);
// The same with output frame k at input time `start` + k / fps (seconds, 0 <= start <=
// the input's duration): start = p / clip.fps picks subsampling phase p, so 120 -> 30 fps
// with p = 0..3 gives the four different frame sets of one take.
Clip resample(const Clip& clip, double fps, double start);

// Folds dropped joints into their kept descendants (docs/FORMAT.md 2.1): each kept joint's new
// local rotation is the product of the local rotations of the dropped joints between it
// and its nearest kept ancestor, and its own, so the world orientation of every kept joint
// is unchanged. Dropped joints end at rest. `kept` holds SMPL indices and must include
// the pelvis (0).
Clip fold_joints(const Clip& clip, const std::vector<int>& kept);

// World positions of the 24 SMPL joints at one frame of a Clip.
std::vector<Vec3> clip_joint_positions(const Clip& clip, int frame);

}  // namespace dancelm
