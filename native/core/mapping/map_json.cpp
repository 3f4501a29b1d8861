// Rig map files (see map_json.h): the reader of the JSON the add-on's core/mapping.to_dict
// writes, with the same checks as its from_dict.
#include "mapping/map_json.h"

#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "base/error.h"

namespace dancelm {
namespace {

using nlohmann::json;

}  // namespace

namespace {

// An optional name field is given unless absent, null or "" (the add-on writes "" for none);
// given, it must be a joint name.
bool given(const json& object, const char* key) {
  if (!object.contains(key)) return false;
  const json& v = object[key];
  return !v.is_null() && !(v.is_string() && v.get<std::string>().empty());
}

}  // namespace

SkeletonMap parse_rig_map(const std::string& text, const std::string& what,
                          const std::vector<std::string>* joint_names) {
  json d;
  try {
    d = json::parse(text);
  } catch (const json::parse_error& e) {
    throw Error(what + ": not JSON (" + e.what() + ")");
  }
  if (!d.is_object() || !d.contains("format") || d["format"] != kRigMapFormat)
    throw Error(what + ": not a DanceLM rig map (expected \"format\": \"" + kRigMapFormat + "\")");
  if (!d.contains("version") || d["version"] != kRigMapVersion)
    throw Error(what + ": version " + (d.contains("version") ? d["version"].dump() : "none") +
                " is not supported (expected " + std::to_string(kRigMapVersion) + ")");
  if (!d.contains("joints") || !d["joints"].is_object())
    throw Error(what + ": \"joints\" must be an object mapping SMPL joint names to joints");
  const std::set<std::string> names =
      joint_names ? std::set<std::string>(joint_names->begin(), joint_names->end())
                  : std::set<std::string>{};
  auto joint = [&](const json& value, const std::string& field) {
    if (!value.is_string() || value.get<std::string>().empty())
      throw Error(what + ": " + field + " must be a joint name");
    const std::string name = value.get<std::string>();
    if (joint_names && !names.count(name))
      throw Error(what + ": " + field + " is '" + name + "', which the skeleton does not have");
    return name;
  };
  SkeletonMap m;
  m.method = "file";
  if (given(d, "preset") && !d["preset"].is_string())
    throw Error(what + ": \"preset\" must be a preset name");
  m.match.profile = given(d, "preset") ? d["preset"].get<std::string>() : std::string();
  m.profile = m.match.profile;
  std::map<std::string, std::string> used;
  for (const auto& [smpl, entry_in] : d["joints"].items()) {
    const int j = smpl_skeleton().find(smpl);
    if (j < 0)
      throw Error(what + ": '" + smpl + "' is not an SMPL joint (expected one of " +
                  join_joint_names(smpl_skeleton().names, 24) + ")");
    json entry = entry_in.is_string() ? json{{"bone", entry_in}} : entry_in;
    if (!entry.is_object())
      throw Error(what + ": joints." + smpl + " must be a joint name or an object");
    if (!entry.contains("bone") || entry["bone"].is_null() ||
        (entry["bone"].is_string() && entry["bone"].get<std::string>().empty()))
      continue;
    m.match.bones[j] = joint(entry["bone"], "joints." + smpl + ".bone");
    if (entry.contains("chain")) {
      if (!entry["chain"].is_array())
        throw Error(what + ": joints." + smpl + ".chain must be a list of joint names");
      for (size_t k = 0; k < entry["chain"].size(); ++k)
        m.match.chains[j].push_back(
            joint(entry["chain"][k], "joints." + smpl + ".chain[" + std::to_string(k) + "]"));
      if (!m.match.chains[j].empty()) {  // a mode without a chain means nothing
        const json mode_value = entry.value("chain_mode", json("twist"));
        const std::string mode = mode_value.is_string() ? mode_value.get<std::string>() : "";
        if (mode != "twist" && mode != "bend")
          throw Error(what + ": joints." + smpl + ".chain_mode is '" +
                      (mode_value.is_string() ? mode : mode_value.dump()) +
                      "', expected twist or bend");
        m.match.chain_modes[j] = mode;
      }
    }
    if (given(entry, "position"))
      m.match.positions[j] = joint(entry["position"], "joints." + smpl + ".position");
    // Informative only (written by the engine): read where they have their type.
    const bool has_confidence = entry.contains("confidence") && entry["confidence"].is_number();
    const bool has_reason = entry.contains("reason") && entry["reason"].is_string();
    m.confidence[j] = has_confidence ? entry["confidence"].get<double>() : 1.0;
    m.reasons[j] = has_reason ? entry["reason"].get<std::string>() : "given by the map file";
    std::vector<std::string> bones{m.match.bones[j]};
    bones.insert(bones.end(), m.match.chains[j].begin(), m.match.chains[j].end());
    for (const auto& b : bones) {
      if (used.count(b))
        throw Error(what + ": joint '" + b + "' is used for both " + used[b] + " and " + smpl);
      used[b] = smpl;
    }
  }
  if (given(d, "root_motion")) m.match.root_motion = joint(d["root_motion"], "root_motion");
  if (d.contains("follows") && !d["follows"].is_null() && !d["follows"].is_object())
    throw Error(what + ": \"follows\" must map joint names to the joint each one copies");
  if (d.contains("follows") && d["follows"].is_object())
    for (const auto& [bone, followed] : d["follows"].items())
      m.match.follows.emplace_back(joint(json(bone), "follows key '" + bone + "'"),
                                   joint(followed, "follows." + bone));
  if (d.contains("axis_conversion") && d.contains("unit_scale")) {
    const json& a = d["axis_conversion"];
    if (!a.is_array() || a.size() != 3)
      throw Error(what + ": axis_conversion must be 3 rows of 3 numbers");
    for (int r = 0; r < 3; ++r) {
      if (!a[r].is_array() || a[r].size() != 3)
        throw Error(what + ": axis_conversion must be 3 rows of 3 numbers");
      for (int c = 0; c < 3; ++c) {
        if (!a[r][c].is_number()) throw Error(what + ": axis_conversion must hold numbers");
        m.frame.axis_conversion(r, c) = a[r][c].get<double>();
      }
    }
    if (!d["unit_scale"].is_number() || !(d["unit_scale"].get<double>() > 0.0))
      throw Error(what + ": unit_scale must be a positive number of metres per unit");
    m.frame.unit_scale = d["unit_scale"].get<double>();
    m.frame.unit_label = "given by the map file";
    m.frame.facing_from = "the map file";
    m.has_rest_frame = true;
  }
  if (m.match.bones[smpl_joint_index("pelvis")].empty())
    throw Error(what + ": the map must name the joint that drives the pelvis");
  return m;
}

SkeletonMap read_rig_map(const std::string& path, const std::vector<std::string>* joint_names) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot read the rig map");
  std::stringstream text;
  text << in.rdbuf();
  return parse_rig_map(text.str(), path, joint_names);
}

}  // namespace dancelm
