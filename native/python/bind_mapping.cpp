// Binding of the mapping engine (mapping/skeleton_map.h): the rig-family profiles, a profile
// resolved on a rig's bone names, the engine's map of a rig (names, parents, rest positions)
// and of a BVH skeleton, and the words a bone name is read as. Maps cross as plain dicts keyed
// by SMPL joint names; the add-on's core/mapping turns them into its Mapping.
#include <pybind11/stl.h>

#include "base/error.h"
#include "bindings.h"
#include "bvh/bvh_clip.h"
#include "mapping/bone_names.h"
#include "mapping/map_json.h"
#include "mapping/rig_profiles.h"
#include "mapping/skeleton_map.h"
#include "numpy_convert.h"

namespace dancelm::python {

namespace {

const std::vector<std::string>& smpl() { return smpl_skeleton().names; }

py::dict settings_dict(const std::vector<std::pair<std::string, std::vector<RigSetting>>>& s) {
  py::dict out;
  for (const auto& [bone, props] : s) {
    py::dict p;
    for (const auto& [name, value] : props) p[py::str(name)] = value;
    out[py::str(bone)] = p;
  }
  return out;
}

py::dict pairs_dict(const std::vector<std::pair<std::string, std::string>>& pairs) {
  py::dict out;
  for (const auto& [a, b] : pairs) out[py::str(a)] = b;
  return out;
}

py::dict match_dict(const ProfileMatch& m) {
  py::dict bones, chains, modes, positions;
  for (int j = 0; j < kSmplJointCount; ++j) {
    const py::str joint(smpl()[j]);
    if (!m.bones[j].empty()) bones[joint] = m.bones[j];
    if (!m.chains[j].empty()) chains[joint] = m.chains[j];
    if (!m.chain_modes[j].empty()) modes[joint] = m.chain_modes[j];
    if (!m.positions[j].empty()) positions[joint] = m.positions[j];
  }
  py::dict d;
  d["preset"] = m.profile;
  d["bones"] = bones;
  d["missing"] = m.missing();
  d["chains"] = chains;
  d["chain_modes"] = modes;
  d["positions"] = positions;
  d["settings"] = settings_dict(m.settings);
  d["follows"] = pairs_dict(m.follows);
  d["root_motion"] = m.root_motion;
  py::list alternatives;
  for (const auto& [p, n] : m.alternatives) alternatives.append(py::make_tuple(p, n));
  d["alternatives"] = alternatives;
  d["notes"] = m.notes;
  return d;
}

py::array_t<double> mat3_array(const Mat3& m) {
  py::array_t<double> out({3, 3});
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) out.mutable_at(i, k) = m(i, k);
  return out;
}

py::dict map_dict(const SkeletonMap& m) {
  py::dict d = match_dict(m.match);
  d["method"] = m.method;
  py::dict confidence, reasons;
  for (int j = 0; j < kSmplJointCount; ++j) {
    if (m.match.bones[j].empty()) continue;
    confidence[py::str(smpl()[j])] = m.confidence[j];
    reasons[py::str(smpl()[j])] = m.reasons[j];
  }
  d["confidence"] = confidence;
  d["reasons"] = reasons;
  d["warnings"] = m.warnings;
  d["missing_required"] = m.missing_required;
  d["upper_body_only"] = m.upper_body_only;
  if (m.has_rest_frame) {
    d["axis_conversion"] = mat3_array(m.frame.axis_conversion);
    d["unit_scale"] = m.frame.unit_scale;
    d["unit"] = m.frame.unit_label;
    d["facing_from"] = m.frame.facing_from;
    d["pose"] = m.frame.pose;
  }
  return d;
}

py::dict profile_dict(const RigProfile& p) {
  py::dict joints, chains, modes, positions;
  for (int j = 0; j < kSmplJointCount; ++j) {
    const py::str joint(smpl()[j]);
    if (!p.joints[j].empty()) joints[joint] = py::tuple(py::cast(p.joints[j]));
    if (!p.chains[j].empty()) chains[joint] = py::tuple(py::cast(p.chains[j]));
    if (!p.chain_modes[j].empty()) modes[joint] = p.chain_modes[j];
    if (!p.positions[j].empty()) positions[joint] = p.positions[j];
  }
  py::dict d;
  d["name"] = p.name;
  d["description"] = p.description;
  d["joints"] = joints;
  d["prefixes"] = py::tuple(py::cast(p.prefixes));
  d["chains"] = chains;
  d["chain_modes"] = modes;
  d["positions"] = positions;
  d["settings"] = settings_dict(p.settings);
  d["follows"] = pairs_dict(p.follows);
  d["root_motion"] = p.root_motion;
  d["priority"] = p.priority;
  d["note"] = p.note;
  return d;
}

SkeletonInput input_of(const std::vector<std::string>& names, const py::object& parents,
                       const py::object& rest_positions, const std::string& what) {
  SkeletonInput in;
  in.names = names;
  if (parents.is_none() != rest_positions.is_none())
    throw Error(what + ": give parents and rest_positions together (or neither: names only)");
  if (!parents.is_none()) {
    in.parents = parents.cast<std::vector<int>>();
    in.rest_positions = vec3_rows(rest_positions.cast<DoubleArray>(), what + ": rest_positions");
    in.validate(what);
  }
  return in;
}

}  // namespace

void bind_mapping(py::module_& m) {
  m.def(
      "rig_profiles",
      [] {
        py::list out;
        for (const auto& p : rig_profiles()) out.append(profile_dict(p));
        return out;
      },
      "The mapping engine's rig-family profiles (the rig presets), in the order they are tried: "
      "dicts with name, description, joints (SMPL joint -> candidate bone names), prefixes, "
      "chains, chain_modes, positions, settings, follows, root_motion, priority, note.");
  m.def(
      "resolve_rig_profile",
      [](const std::vector<std::string>& bone_names, const std::string& name, bool missing_note) {
        return match_dict(resolve_profile(bone_names, rig_profile(name), missing_note));
      },
      py::arg("bone_names"), py::arg("profile"), py::arg("missing_note") = true,
      "A profile's mapping on a rig with these bone names: dict with preset, bones, missing, "
      "chains, chain_modes, positions, settings, follows, root_motion, alternatives, notes. "
      "Raises ValueError naming the known profiles when `profile` is unknown.");
  m.def(
      "map_rig",
      [](const std::vector<std::string>& names, const py::object& parents,
         const py::object& rest_positions, const std::string& what) {
        const SkeletonInput in = input_of(names, parents, rest_positions, what);
        SkeletonMap result;
        {
          py::gil_scoped_release release;
          result = map_rig(in, what);
        }
        return map_dict(result);
      },
      py::arg("names"), py::arg("parents") = py::none(), py::arg("rest_positions") = py::none(),
      py::arg("what") = "rig",
      "The mapping engine's map of a rig: by a preset when one maps every required joint by "
      "name, else (with parents and rest_positions: (J, 3) world heads, any axes and unit) by "
      "its hierarchy and rest pose. The dict of resolve_rig_profile plus method ('preset', "
      "'structure' or '' for nothing), confidence and reasons (SMPL joint -> value), warnings, "
      "missing_required, upper_body_only and, for a map by structure, axis_conversion (rig "
      "axes -> SMPL's), unit_scale, unit, facing_from and pose.");
  m.def(
      "map_bvh_skeleton",
      [](const std::string& path, const py::object& map_file) {
        Bvh bvh;
        {
          py::gil_scoped_release release;
          bvh = read_bvh(path);
        }
        BvhClipOptions options;
        if (!map_file.is_none()) options.map_file = map_file.cast<std::string>();
        return map_dict(bvh_skeleton_map(bvh, options));
      },
      py::arg("path"), py::arg("map_file") = py::none(),
      "The mapping engine's map of a BVH file's skeleton (as read_bvh uses it): the dict of "
      "map_rig, method 'convention', 'structure' or 'file'. Raises ValueError naming what is "
      "missing for a skeleton that is not a humanoid.");
  m.def(
      "parse_rig_map",
      [](const std::string& text, const std::string& what, const py::object& joint_names) {
        if (joint_names.is_none()) return map_dict(parse_rig_map(text, what));
        const auto names = joint_names.cast<std::vector<std::string>>();
        return map_dict(parse_rig_map(text, what, &names));
      },
      py::arg("text"), py::arg("what") = "rig map", py::arg("joint_names") = py::none(),
      "A rig map file's JSON text (docs/FORMAT.md, \"Rig maps\") as `--map FILE.json` reads it: "
      "the dict of map_rig, method 'file'. With joint_names, every joint it names must be one "
      "of them. Raises ValueError naming `what` and the field that is wrong.");
  m.def(
      "required_smpl_joints", [] { return required_smpl_joints(); },
      "The SMPL joints a full-body map must have (an upper-body rig: those that are not legs).");
  m.def(
      "bone_name_words",
      [](const std::string& name) {
        const BoneName b = analyse_bone_name(name);
        py::dict d;
        d["words"] = b.words;
        d["side"] = b.side == Side::kLeft ? "left" : b.side == Side::kRight ? "right" : "";
        d["part"] = body_part_name(b.part);
        d["twist"] = b.twist;
        d["helper"] = b.helper;
        return d;
      },
      py::arg("name"),
      "What the engine reads in a bone name: words, side ('left', 'right' or ''), part, twist "
      "and helper flags.");
}

}  // namespace dancelm::python
