// Binding of the BVH reader and writer (bvh.h, bvh_conventions.h): read_bvh, write_bvh,
// bvh_info and bvh_conventions. Clips cross as the lead's Clip class (bind_core.cpp).
#include <pybind11/stl.h>

#include "base/error.h"
#include "bindings.h"
#include "bvh/bvh_clip.h"
#include "bvh/bvh_conventions.h"
#include "bvh/bvh_reader.h"
#include "bvh/bvh_writer.h"

namespace dancelm::python {

namespace {

namespace py = pybind11;

Clip read_bvh_py(const std::string& path, const py::object& fps, const py::object& convention,
                 const py::object& map_file) {
  BvhClipOptions options;
  if (!fps.is_none()) {
    options.fps = fps.cast<double>();
    if (!(options.fps > 0.0))
      throw Error(path + ": fps must be positive, got " + std::to_string(options.fps));
  }
  if (!convention.is_none()) options.convention = convention.cast<std::string>();
  if (!map_file.is_none()) options.map_file = map_file.cast<std::string>();
  py::gil_scoped_release release;
  return bvh_to_clip(read_bvh(path), options);
}

py::dict bvh_info_py(const std::string& path, const py::object& map_file) {
  Bvh bvh;
  {
    py::gil_scoped_release release;
    bvh = read_bvh(path);
  }
  BvhClipOptions options;
  if (!map_file.is_none()) options.map_file = map_file.cast<std::string>();
  const SkeletonMap map = bvh_skeleton_map(bvh, options);
  const Retarget retarget = bvh_retarget(bvh, map);
  py::dict joint_map;
  for (int j = 0; j < kSmplJointCount; ++j)
    if (retarget.rig_joint(j) >= 0)
      joint_map[py::str(smpl_skeleton().names[j])] = map.match.bones[j];
  py::dict info;
  info["path"] = path;
  info["joints"] = bvh.skeleton.names;
  info["frames"] = bvh.frames;
  info["fps"] = bvh.fps();
  info["frame_time"] = bvh.frame_time;
  // A convention's name, or "auto" (the engine's map by structure) or "file" (a map file).
  info["convention"] = map.method == "convention" ? map.profile
                       : map.method == "file"     ? std::string("file")
                                                  : std::string("auto");
  info["convention_description"] = map.method == "convention"
                                       ? bvh_convention(map.profile).description
                                       : std::string(
                                             "mapped by the engine from the hierarchy and "
                                             "rest pose (") +
                                             map.frame.facing_from + ", " + map.frame.pose + ")";
  info["unit"] = map.frame.unit_label;
  info["unit_scale"] = map.frame.unit_scale;
  info["mapped_smpl_joints"] = retarget.mapped_smpl_joints();
  info["joint_map"] = joint_map;
  info["warnings"] = map.warnings;
  return info;
}

}  // namespace

void bind_bvh(py::module_& m) {
  m.def("read_bvh", &read_bvh_py, py::arg("path"), py::arg("fps") = py::none(),
        py::arg("convention") = py::none(), py::arg("map_file") = py::none(),
        "Reads a BVH file onto the SMPL skeleton as a Clip. The mapping engine maps its skeleton "
        "(a known convention by joint names, else its hierarchy and rest pose) unless "
        "`convention` names one (see bvh_conventions()) or `map_file` gives a rig map JSON; "
        "units become metres. "
        "`fps` "
        "overrides the frame rate the file states (the frames are kept, not resampled). Bad files "
        "raise "
        "ValueError naming the file and line.");
  m.def(
      "write_bvh",
      [](const Clip& clip, const std::string& path) {
        py::gil_scoped_release release;
        write_bvh(clip, path);
      },
      py::arg("clip"), py::arg("path"),
      "Writes a Clip as BVH on the SMPL skeleton (metres, joints named as SMPL), through a "
      "temporary file "
      "that is renamed into place.");
  m.def("bvh_info", &bvh_info_py, py::arg("path"), py::arg("map_file") = py::none(),
        "What read_bvh would make of a file: dict with path, joints, frames, fps, frame_time, "
        "convention (a convention's name, 'auto' for the engine's map by structure, 'file'), "
        "convention_description, unit, unit_scale (metres per unit), mapped_smpl_joints, "
        "joint_map (SMPL joint -> BVH joint) and warnings.");
  m.def(
      "bvh_conventions",
      [] {
        py::dict all;
        for (const auto& c : bvh_conventions()) all[py::str(c.name)] = c.description;
        return all;
      },
      "The BVH skeleton conventions read_bvh knows: name -> description.");
  m.def(
      "bvh_convention_joints",
      [](const std::string& name) {
        const BvhConvention& c = bvh_convention(name);
        const auto& smpl = smpl_skeleton().names;
        py::dict joints;
        for (size_t j = 0; j < c.smpl_to_bvh.size(); ++j)
          if (!c.smpl_to_bvh[j].empty()) joints[py::str(smpl[j])] = c.smpl_to_bvh[j];
        return joints;
      },
      py::arg("name"),
      "SMPL joint -> the joint name that drives it in files of this convention (unmapped joints "
      "left "
      "out). Raises naming the known conventions when `name` is unknown.");
}

}  // namespace dancelm::python
