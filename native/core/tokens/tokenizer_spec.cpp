// TokenizerSpec: defaults, validation and JSON (docs/FORMAT.md, "Tokenizer spec").
#include "tokens/tokenizer_spec.h"

#include <cmath>
#include <nlohmann/json.hpp>
#include <set>

#include "base/error.h"
#include "motion/skeleton.h"

namespace dancelm {

const std::array<const char*, 4> kConditionGroups = {"dancer", "genre", "music", "source"};
const std::array<const char*, kRootChannels> kRootChannelNames = {
    "root.heading_delta", "root.forward", "root.sideways", "root.height"};
const std::array<const char*, kContactChannels> kContactChannelNames = {"contact.left_foot",
                                                                        "contact.right_foot"};

namespace {
constexpr double kPi = 3.14159265358979323846;
const char* kSpecFormat = "dancelm-tokenizer";

const std::vector<std::string>& paper_joints() {
  static const std::vector<std::string> joints = {
      "pelvis",         "left_hip",    "right_hip",  "left_knee", "right_knee",
      "left_ankle",     "right_ankle", "spine3",     "neck",      "left_shoulder",
      "right_shoulder", "left_elbow",  "right_elbow"};
  return joints;
}

bool valid_condition_value(const std::string& v) {
  if (v.empty()) return false;
  for (char c : v)
    if (c == ' ' || c == ':' || c == '<' || c == '>' || c == '\n' || c == '\t') return false;
  return true;
}
}  // namespace

std::vector<std::string> TokenizerSpec::channel_names(const std::vector<std::string>& joints,
                                                      bool root_channels, bool contact_channels) {
  std::vector<std::string> names;
  if (contact_channels)
    for (const char* n : kContactChannelNames) names.emplace_back(n);
  if (root_channels)
    for (const char* n : kRootChannelNames) names.emplace_back(n);
  for (const auto& j : joints)
    for (const char* axis : {".x", ".y", ".z"}) names.push_back(j + axis);
  return names;
}

TokenizerSpec TokenizerSpec::default_spec(const std::string& root_height, bool contact_channels) {
  TokenizerSpec spec;
  spec.joints = paper_joints();
  spec.root_height = root_height;
  spec.contact_channels = contact_channels;
  for (const auto& name : channel_names(spec.joints, true, contact_channels)) {
    ChannelRange r{name, -kPi, kPi};
    if (name.rfind("contact.", 0) == 0) r = {name, 0.0, 1.0};
    if (name == "root.heading_delta") r = {name, -0.5, 0.5};
    if (name == "root.forward" || name == "root.sideways") r = {name, -0.2, 0.2};
    if (name == "root.height") r = {name, 0.0, 2.0};
    spec.channels.push_back(r);
  }
  for (const char* g : kConditionGroups) spec.conditions[g] = {"none"};
  spec.validate("default tokenizer spec");
  return spec;
}

void TokenizerSpec::validate(const std::string& what) const {
  if (!std::isfinite(fps) || fps <= 0 || fps > 1000)
    throw Error(what + ": fps must be in (0, 1000], got " + std::to_string(fps));
  if (bins < 2 || bins > kMaxBins)
    throw Error(what + ": bins must be in [2, " + std::to_string(kMaxBins) + "], got " +
                std::to_string(bins));
  if (joints.empty()) throw Error(what + ": joints is empty");
  int previous = -1;
  for (const auto& j : joints) {
    int index = 0;
    try {
      index = smpl_joint_index(j);  // throws with the list of valid names
    } catch (const Error& e) {      // which says what, not where: the file (or spec) comes first
      throw Error(what + ": joints: " + e.what());
    }
    if (index <= previous)
      throw Error(what + ": joints must be distinct and in SMPL order ('" + j +
                  "' is out of place)");
    previous = index;
  }
  if (joints.front() != "pelvis") throw Error(what + ": joints must include 'pelvis'");
  if (root_height != kRootHeightAbsolute && root_height != kRootHeightFloor)
    throw Error(what + ": root_height must be 'absolute' or 'floor', got '" + root_height + "'");
  if (height_from_floor() && !root_channels)
    throw Error(what + ": root_height 'floor' needs root_channels");
  const auto names = channel_names(joints, root_channels, contact_channels);
  if (channels.size() != names.size())
    throw Error(what + ": " + std::to_string(channels.size()) + " channel ranges for " +
                std::to_string(names.size()) + " channels");
  for (size_t c = 0; c < names.size(); ++c) {
    if (channels[c].name != names[c])
      throw Error(what + ": channel " + std::to_string(c) + " is '" + channels[c].name +
                  "', expected '" + names[c] + "'");
    if (!std::isfinite(channels[c].lo) || !std::isfinite(channels[c].hi) ||
        !(channels[c].lo < channels[c].hi))
      throw Error(what + ": channel '" + names[c] + "' needs finite lo < hi");
    if (static_cast<int>(c) < root_channel_offset() &&
        (channels[c].lo != 0.0 || channels[c].hi != 1.0))
      throw Error(what + ": contact channel '" + names[c] + "' must have lo 0 and hi 1");
  }
  size_t vocab = bins + 2;
  for (const char* g : kConditionGroups) {
    auto it = conditions.find(g);
    if (it == conditions.end())
      throw Error(what + ": conditions lack the group '" + std::string(g) + "'");
    const auto& values = it->second;
    if (values.empty() || values.front() != "none")
      throw Error(what + ": conditions group '" + std::string(g) + "' must start with 'none'");
    std::set<std::string> seen;
    for (const auto& v : values) {
      if (!valid_condition_value(v))
        throw Error(what + ": condition value '" + v + "' in group '" + g +
                    "' must be non-empty, without spaces, ':', '<' or '>'");
      if (!seen.insert(v).second)
        throw Error(what + ": condition value '" + v + "' appears twice in group '" + g + "'");
    }
    vocab += values.size();
  }
  if (conditions.size() != kConditionGroups.size())
    throw Error(what + ": conditions has groups other than dancer, genre, music, source");
  if (vocab > 65535)
    throw Error(what + ": vocabulary of " + std::to_string(vocab) + " exceeds uint16 ids");
}

int TokenizerSpec::version() const { return (height_from_floor() || contact_channels) ? 2 : 1; }

std::string TokenizerSpec::to_json() const {
  nlohmann::ordered_json j;
  j["format"] = kSpecFormat;
  j["version"] = version();
  j["fps"] = fps;
  j["bins"] = bins;
  j["joints"] = joints;
  j["root_channels"] = root_channels;
  if (version() >= 2) {
    j["root_height"] = root_height;
    j["contact_channels"] = contact_channels;
  }
  j["channels"] = nlohmann::ordered_json::array();
  for (const auto& c : channels)
    j["channels"].push_back({{"name", c.name}, {"lo", c.lo}, {"hi", c.hi}});
  j["conditions"] = nlohmann::ordered_json::object();
  for (const char* g : kConditionGroups) {
    auto it = conditions.find(g);
    j["conditions"][g] = it == conditions.end() ? std::vector<std::string>{"none"} : it->second;
  }
  return j.dump(1);
}

TokenizerSpec TokenizerSpec::from_json(const std::string& text, const std::string& what) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (
      const nlohmann::json::exception& e) {  // parse_error, and out_of_range for a too large number
    throw Error(what + ": tokenizer spec is not valid JSON (" + e.what() + ")");
  }
  const auto field = [&](const char* name) -> const nlohmann::json& {
    if (!j.is_object() || !j.contains(name))
      throw Error(what + ": tokenizer spec lacks the field '" + std::string(name) + "'");
    return j.at(name);
  };
  // An integer field within [lo, hi]: a float (6.7e92) or a huge integer converted to int
  // would be undefined behaviour or a wrapped value, not an error (found by fuzz_model_file).
  const auto integer_field = [&](const char* name, int64_t lo, int64_t hi) -> int {
    const nlohmann::json& v = field(name);
    if (!v.is_number_integer() || v.get<int64_t>() < lo || v.get<int64_t>() > hi)
      throw Error(what + ": tokenizer spec field '" + std::string(name) +
                  "' must be an integer from " + std::to_string(lo) + " to " + std::to_string(hi) +
                  ", got " + v.dump());
    return static_cast<int>(v.get<int64_t>());
  };
  TokenizerSpec spec;
  try {
    if (field("format").get<std::string>() != kSpecFormat)
      throw Error(what + ": field 'format' must be '" + std::string(kSpecFormat) + "'");
    const int version = integer_field("version", 1, 1 << 20);
    if (version > kTokenizerFormatVersion || version < 1)
      throw Error(what + ": tokenizer spec version " + std::to_string(version) +
                  " is not supported (this build reads version " +
                  std::to_string(kTokenizerFormatVersion) + ")");
    spec.fps = field("fps").get<double>();
    spec.bins = integer_field("bins", 1, 1 << 20);
    spec.joints = field("joints").get<std::vector<std::string>>();
    spec.root_channels = field("root_channels").get<bool>();
    if (version >= 2) {
      spec.root_height = field("root_height").get<std::string>();
      spec.contact_channels = field("contact_channels").get<bool>();
    } else {
      for (const char* name : {"root_height", "contact_channels"})
        if (j.contains(name))
          throw Error(what + ": tokenizer spec version 1 has no field '" + name +
                      "' (it came with version 2)");
    }
    for (const auto& c : field("channels")) {
      if (!c.is_object() || !c.contains("name") || !c.contains("lo") || !c.contains("hi"))
        throw Error(what + ": each entry of 'channels' needs name, lo and hi");
      spec.channels.push_back(
          {c.at("name").get<std::string>(), c.at("lo").get<double>(), c.at("hi").get<double>()});
    }
    for (const auto& [group, values] : field("conditions").items())
      spec.conditions[group] = values.get<std::vector<std::string>>();
  } catch (const nlohmann::json::exception& e) {
    throw Error(what + ": tokenizer spec has a field of the wrong type (" + e.what() + ")");
  }
  spec.validate(what);
  return spec;
}

}  // namespace dancelm
