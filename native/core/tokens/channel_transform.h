// The channel transform between a Clip and channel values, one row per frame (docs/FORMAT.md
// 2.1 joint folding, 2.2 channels, 2.4 decoding the root): root channels first (heading
// change, forward and sideways step in the previous heading frame, height), then x, y, z
// of each kept joint's axis-angle vector in SMPL order, the pelvis with its heading removed.
// The tokenizer (tokenizer.h) bins these values.
#pragma once
#include <string>
#include <vector>

#include "motion/clip.h"
#include "tokens/tokenizer_spec.h"

namespace dancelm {

// Heading and horizontal position of the frame before the first decoded frame: decoding
// integrates the root channels from here, so a continuation starts where the dancer stands.
// With root_height "floor", decoded heights are above `floor` (the prompt's floor; 0, the
// model's own floor, without a prompt).
struct RootState {
  double heading = 0.0;  // radians about +Y, 0 = facing +Z
  double x = 0.0;
  double z = 0.0;
  double floor = 0.0;  // metres; used by root_height "floor" only
};

// The state of the root at `frame` (heading and horizontal position) of a Clip at any fps;
// its floor is 0 (Tokenizer::start_state fills in the clip's floor).
RootState root_state_at(const Clip& clip, int frame);

class ChannelTransform {
 public:
  // The spec's fps, joints, root_channels and channel names (the ranges are not used).
  explicit ChannelTransform(const TokenizerSpec& spec);

  int channels() const { return static_cast<int>(names_.size()); }
  // SMPL indices of the kept joints, in SMPL order.
  const std::vector<int>& kept() const { return kept_; }

  // Channel values of a clip at the spec's fps (resampled, folded): T * channels. Contact
  // channels hold the contact rule's 0/1 labels; with root_height "floor" the height is
  // above floor_height(clip).
  std::vector<double> channel_values(const Clip& clip) const;
  // The clip's floor (the one floor rule) at the spec's fps; 0 with root_height "absolute".
  double floor_height(const Clip& clip) const;
  // Clip from channel values (T * channels), integrating the root channels from `start`
  // (its floor added to the heights with root_height "floor"; contact channels are not part
  // of a Clip). Throws dancelm::Error for a size that is not a whole number of frames and for NaN
  // or infinite values (naming the frame and channel).
  Clip clip_from_channels(const std::vector<double>& values, const RootState& start) const;

 private:
  double fps_;
  bool root_channels_;
  bool height_from_floor_;
  bool contact_channels_;
  std::vector<int> kept_;
  std::vector<std::string> names_;
};

}  // namespace dancelm
