// The tokenizer: one word per frame (docs/FORMAT.md is the normative description).
// Channels per frame come from the channel transform (channel_transform.h); each channel
// is binned uniformly into `bins` between its lo and hi. Vocabulary: bins 0..bins-1, SEP,
// BOS, then conditioning tokens by group (dancer, genre, music, source), each group
// starting with "none".
#pragma once
#include <map>
#include <string>
#include <vector>

#include "motion/clip.h"
#include "tokens/channel_transform.h"
#include "tokens/tokenizer_spec.h"

namespace dancelm {

// Conditioning values by group; a missing group means "none".
using Conditions = std::map<std::string, std::string>;

struct QuantizationReport;  // quantization_report.h

class Tokenizer {
 public:
  explicit Tokenizer(TokenizerSpec spec);
  const TokenizerSpec& spec() const { return spec_; }

  int bins() const { return spec_.bins; }
  int channels() const { return static_cast<int>(spec_.channels.size()); }
  int tokens_per_frame() const { return channels() + 1; }  // channels + SEP
  int sep_id() const { return spec_.bins; }
  int bos_id() const { return spec_.bins + 1; }
  int vocab_size() const;
  int prefix_length() const { return 1 + static_cast<int>(kConditionGroups.size()); }
  bool is_bin(int id) const { return id >= 0 && id < spec_.bins; }
  // Contact channels come first (spec.contact_channels); the grammar allows them only the
  // bins 0 (no contact) and bins - 1 (contact).
  int contact_channels() const { return spec_.root_channel_offset(); }
  bool is_contact_channel(int channel) const { return channel < contact_channels(); }
  bool allowed_bin(int channel, int bin) const {
    return is_bin(bin) && (!is_contact_channel(channel) || bin == 0 || bin == spec_.bins - 1);
  }

  // Id of a conditioning token; throws dancelm::Error listing the valid values.
  int condition_id(const std::string& group, const std::string& value) const;
  // "<group:value>" of an id, or throws.
  std::string token_name(int id) const;
  // BOS then one token per group.
  std::vector<int> prefix(const Conditions& conditions) const;
  // Channel indices of a kept joint (3, x y z); throws naming the joint if not kept.
  std::vector<int> joint_channels(const std::string& joint) const;

  // Channel values of a clip at the spec's fps (resampled, folded): T * channels
  // (channel_transform.h).
  std::vector<double> channel_values(const Clip& clip) const {
    return transform_.channel_values(clip);
  }
  int bin_of(int channel, double value) const;
  double bin_centre(int channel, int bin) const;
  // Bin ids of every frame, T * channels, no separators.
  std::vector<int> encode_frames(const Clip& clip) const;
  // The whole sequence: prefix, then each frame followed by SEP.
  std::vector<int> encode(const Clip& clip, const Conditions& conditions) const;
  // A sequence starting with BOS (prefix read and checked) or with a frame; the last SEP
  // may be missing. Throws dancelm::Error naming the position of anything malformed.
  Clip decode(const std::vector<int>& ids, const RootState& start = RootState()) const;
  // The bins of every frame of such a sequence (frames * channels), checked as decode does.
  std::vector<int> frame_bins(const std::vector<int>& ids) const;
  // The contact labels of a sequence's frames (prefix optional, as decode): frames * 2
  // values 0/1, left then right. Throws when the spec has no contact channels.
  std::vector<int> decode_contacts(const std::vector<int>& ids) const;
  // SMPL indices of the kept joints, in SMPL order.
  const std::vector<int>& kept_joints() const { return transform_.kept(); }
  // The clip's floor at the spec's fps (the one floor rule); 0 with root_height "absolute".
  double floor_height(const Clip& clip) const { return transform_.floor_height(clip); }
  // The root state at `frame` of a clip with the clip's floor: decoding from it continues
  // the clip where and on the floor where its dancer stands.
  RootState start_state(const Clip& clip, int frame) const;
  // Conditions named by a sequence's prefix (empty if it has none).
  Conditions decode_conditions(const std::vector<int>& ids) const;
  // Clip from channel values (T * channels), integrating the root channels from `start`.
  Clip clip_from_channels(const std::vector<double>& values, const RootState& start) const {
    return transform_.clip_from_channels(values, start);
  }

  // The text form (text_form.h: tokens_to_text, tokens_from_text).
  std::string to_text(const std::vector<int>& ids) const;
  std::vector<int> from_text(const std::string& text) const;

  // The same as quantization_report(*this, clip) (quantization_report.h).
  QuantizationReport quantization_report(const Clip& clip) const;

  // Per-channel ranges fitted on clips: the `percentile` and 100 - `percentile`
  // percentiles of each channel's values, widened when degenerate (the same as
  // fit_channel_ranges, range_fitting.h).
  static TokenizerSpec fit(const TokenizerSpec& base, const std::vector<Clip>& clips,
                           double percentile = 0.1);

 private:
  TokenizerSpec spec_;
  ChannelTransform transform_;  // also holds the kept joints
  std::vector<int> group_offset_;
};

}  // namespace dancelm
