// The tokenizer's spec: frame rate, bins, kept joints, per-channel ranges and conditioning
// values, with its JSON form (docs/FORMAT.md, "Tokenizer spec"). tokenizer.h builds on it.
#pragma once
#include <array>
#include <map>
#include <string>
#include <vector>

namespace dancelm {

// Version 2 added root_height and contact_channels; a spec using neither is still written
// as version 1, which older builds read.
constexpr int kTokenizerFormatVersion = 2;
constexpr int kMaxBins = 512;                              // size of the text alphabet
extern const std::array<const char*, 4> kConditionGroups;  // dancer, genre, music, source
// The root channels come first in every frame when a spec has them (heading change,
// forward, sideways, height).
constexpr int kRootChannels = 4;
extern const std::array<const char*, kRootChannels> kRootChannelNames;
// With contact_channels, the foot-contact channels come first in every frame (left, right),
// before the root channels; their range is fixed to [0, 1], so 0/1 are bins 0 and bins-1.
constexpr int kContactChannels = 2;
extern const std::array<const char*, kContactChannels> kContactChannelNames;
// root_height: the pelvis's height above the world origin, or above the clip's floor.
constexpr const char* kRootHeightAbsolute = "absolute";
constexpr const char* kRootHeightFloor = "floor";

struct ChannelRange {
  std::string name;  // "root.heading_delta", ..., "left_hip.x"
  double lo = -1.0;
  double hi = 1.0;
};

struct TokenizerSpec {
  double fps = 30.0;
  int bins = 256;
  std::vector<std::string> joints;  // SMPL names; default: the paper's 13
  bool root_channels = true;
  std::string root_height = kRootHeightAbsolute;  // or kRootHeightFloor (needs root channels)
  bool contact_channels = false;
  std::vector<ChannelRange> channels;  // one per channel, in channel order
  // group -> values, each list starting with "none"; all four groups always present.
  std::map<std::string, std::vector<std::string>> conditions;

  // The default spec: 30 fps, 256 bins, 13 joints, root channels, ranges of +-pi (root
  // steps +-0.5 m, height 0..2 m) until fitted, and only "none" conditions; with the given
  // root_height and contact channels (their range fixed to [0, 1]).
  static TokenizerSpec default_spec(const std::string& root_height = kRootHeightAbsolute,
                                    bool contact_channels = false);
  // Channel names for joints/root_channels/contact_channels (without ranges).
  static std::vector<std::string> channel_names(const std::vector<std::string>& joints,
                                                bool root_channels, bool contact_channels = false);
  bool height_from_floor() const { return root_height == kRootHeightFloor; }
  // The first root channel and the first joint channel of a frame.
  int root_channel_offset() const { return contact_channels ? kContactChannels : 0; }
  int joint_channel_offset() const {
    return root_channel_offset() + (root_channels ? kRootChannels : 0);
  }
  // The version to_json writes: 1 without the fields of version 2, else 2.
  int version() const;
  std::string to_json() const;
  // Throws dancelm::Error naming the field for anything missing or invalid.
  static TokenizerSpec from_json(const std::string& json_text, const std::string& what);
  void validate(const std::string& what) const;
};

}  // namespace dancelm
