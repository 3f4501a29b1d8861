// The tokenizer's spec: frame rate, bins, kept joints, per-channel ranges and conditioning
// values, with its JSON form (docs/FORMAT.md, "Tokenizer spec"). tokenizer.h builds on it.
#pragma once
#include <array>
#include <map>
#include <string>
#include <vector>

namespace dancelm {

constexpr int kTokenizerFormatVersion = 1;
constexpr int kMaxBins = 512;                              // size of the text alphabet
extern const std::array<const char*, 4> kConditionGroups;  // dancer, genre, music, source
// The root channels come first in every frame when a spec has them (heading change,
// forward, sideways, height).
constexpr int kRootChannels = 4;
extern const std::array<const char*, kRootChannels> kRootChannelNames;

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
  std::vector<ChannelRange> channels;  // one per channel, in channel order
  // group -> values, each list starting with "none"; all four groups always present.
  std::map<std::string, std::vector<std::string>> conditions;

  // The default spec: 30 fps, 256 bins, 13 joints, root channels, ranges of +-pi (root
  // steps +-0.5 m, height 0..2 m) until fitted, and only "none" conditions.
  static TokenizerSpec default_spec();
  // Channel names for joints/root_channels (without ranges).
  static std::vector<std::string> channel_names(const std::vector<std::string>& joints,
                                                bool root_channels);
  std::string to_json() const;
  // Throws dancelm::Error naming the field for anything missing or invalid.
  static TokenizerSpec from_json(const std::string& json_text, const std::string& what);
  void validate(const std::string& what) const;
};

}  // namespace dancelm
