// Binding of retargeting (retarget.h): a rig skeleton given as arrays (names, parents, rest
// world positions and orientations — for Blender, the bones' rest matrices in armature
// space), a joint map, and the two directions between the rig's motion and a Clip. The
// Blender add-on gathers these arrays with foreach_get and writes the results back with
// foreach_set, so every array here is a plain (T, ...) float64 block.
#include <pybind11/stl.h>

#include <map>

#include "base/error.h"
#include "bindings.h"
#include "motion/retarget.h"
#include "numpy_convert.h"

namespace dancelm::python {

namespace {

std::vector<Mat3> mat3_rows(const DoubleArray& a, const std::string& field) {
  const auto info = a.request();
  if (info.ndim < 2 || info.shape[info.ndim - 1] != 3 || info.shape[info.ndim - 2] != 3)
    throw Error(field + ": expected an array whose last two axes are 3 x 3");
  const size_t n = static_cast<size_t>(a.size() / 9);
  const double* d = a.data();
  std::vector<Mat3> out(n);
  for (size_t k = 0; k < n; ++k)
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) out[k](i, j) = d[9 * k + 3 * i + j];
  return out;
}

py::array_t<double> mat3_array(const std::vector<Mat3>& m, const std::vector<ssize_t>& shape) {
  py::array_t<double> out(shape);
  double* d = out.mutable_data();
  for (size_t k = 0; k < m.size(); ++k)
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) d[9 * k + 3 * i + j] = m[k](i, j);
  return out;
}

Mat3 mat3_from(const DoubleArray& a, const std::string& field) {
  if (a.ndim() != 2 || a.shape(0) != 3 || a.shape(1) != 3)
    throw Error(field + ": expected a 3x3 matrix");
  return mat3_rows(a, field)[0];
}

// SMPL joint index of a dictionary key, naming the argument when it is not an SMPL joint.
int smpl_key(const std::string& name, const std::string& field) {
  const auto& names = smpl_skeleton().names;
  for (int j = 0; j < kSmplJointCount; ++j)
    if (names[j] == name) return j;
  throw Error(field + ": '" + name + "' is not an SMPL joint name");
}

Retarget make_retarget(const std::vector<std::string>& names, const std::vector<int>& parents,
                       const DoubleArray& rest_positions, const DoubleArray& rest_orientations,
                       const std::vector<std::string>& rig_joints,
                       const py::object& axis_conversion, double unit_scale,
                       const std::string& what, const py::object& position_joints,
                       const std::map<std::string, std::vector<std::string>>& chains,
                       const std::map<std::string, std::string>& chain_modes,
                       const py::object& rest_directions, bool scale_root_by_legs, bool in_place,
                       const std::map<std::string, std::string>& parent_overrides) {
  RigSkeleton rig;
  rig.names = names;
  rig.parents = parents;
  rig.rest_positions = vec3_rows(rest_positions, what + ": rest_positions");
  rig.rest_orientations = mat3_rows(rest_orientations, what + ": rest_orientations");
  SmplJointMap map;
  if (rig_joints.size() != static_cast<size_t>(kSmplJointCount))
    throw Error(what +
                ": rig_joints must name one rig joint (or \"\") per SMPL joint, 24 in all; got " +
                std::to_string(rig_joints.size()));
  map.rig_joints = rig_joints;
  if (!axis_conversion.is_none())
    map.axis_conversion =
        mat3_from(axis_conversion.cast<DoubleArray>(), what + ": axis_conversion");
  map.unit_scale = unit_scale;
  if (!position_joints.is_none()) {
    map.position_joints = position_joints.cast<std::vector<std::string>>();
    if (map.position_joints.size() != static_cast<size_t>(kSmplJointCount))
      throw Error(
          what +
          ": position_joints must name one rig joint (or \"\") per SMPL joint, 24 in all; got " +
          std::to_string(map.position_joints.size()));
  }
  for (const auto& [joint, links] : chains) map.chains[smpl_key(joint, what + ": chains")] = links;
  for (const auto& [joint, mode] : chain_modes) {
    const int j = smpl_key(joint, what + ": chain_modes");
    if (mode == "twist")
      map.chain_modes[j] = ChainMode::kTwist;
    else if (mode == "bend")
      map.chain_modes[j] = ChainMode::kBend;
    else
      throw Error(what + ": chain_modes['" + joint + "'] is '" + mode +
                  "', expected 'twist' or 'bend'");
  }
  if (!rest_directions.is_none())
    rig.rest_directions =
        vec3_rows(rest_directions.cast<DoubleArray>(), what + ": rest_directions");
  map.scale_root_by_legs = scale_root_by_legs;
  map.in_place = in_place;
  map.parent_overrides.assign(parent_overrides.begin(), parent_overrides.end());
  return Retarget(std::move(rig), std::move(map), what);
}

RigMotion motion_from(const Retarget& r, double fps, const DoubleArray& root_positions,
                      const DoubleArray& local_rotations) {
  const auto p = root_positions.request();
  const auto l = local_rotations.request();
  if (p.ndim != 2 || p.shape[1] != 3) throw Error("root_positions must have shape (T, 3)");
  if (l.ndim != 4 || l.shape[0] != p.shape[0] || l.shape[1] != r.rig().size() || l.shape[2] != 3 ||
      l.shape[3] != 3)
    throw Error("local_rotations must have shape (T, " + std::to_string(r.rig().size()) +
                ", 3, 3) with T = " + std::to_string(p.shape[0]));
  RigMotion m;
  m.fps = fps;
  m.root_positions = vec3_rows(root_positions, "root_positions");
  m.local_rotations = mat3_rows(local_rotations, "local_rotations");
  return m;
}

}  // namespace

void bind_retarget(py::module_& m) {
  m.def(
      "blender_to_smpl_axes", [] { return mat3_array({blender_to_smpl_axes()}, {3, 3}); },
      "Axis conversion from Blender's world (Z up, facing -Y) to SMPL's (Y up, facing +Z).");

  py::class_<Retarget>(
      m, "Retarget",
      "Maps a rig's motion onto SMPL (a Clip) and back (retarget.h). The rig is given "
      "by joint names, parents (-1 for the root, parents before children), rest "
      "world positions (J,3) and rest world orientations (J,3,3); rig_joints names "
      "the rig joint driving each of the 24 SMPL joints, or \"\".")
      .def(
          py::init(&make_retarget), py::arg("names"), py::arg("parents"), py::arg("rest_positions"),
          py::arg("rest_orientations"), py::arg("rig_joints"),
          py::arg("axis_conversion") = py::none(), py::arg("unit_scale") = 1.0,
          py::arg("what") = "rig", py::kw_only(), py::arg("position_joints") = py::none(),
          py::arg("chains") = std::map<std::string, std::vector<std::string>>(),
          py::arg("chain_modes") = std::map<std::string, std::string>(),
          py::arg("rest_directions") = py::none(), py::arg("scale_root_by_legs") = false,
          py::arg("in_place") = false,
          py::arg("parent_overrides") = std::map<std::string, std::string>(),
          "Optional (keywords): position_joints (24 names or \"\": the rig joint whose head marks "
          "an SMPL joint's place when the driving joint sits elsewhere), chains ({SMPL joint: [rig "
          "joints below the driving one sharing its rotation]}), chain_modes ({SMPL joint: 'twist' "
          "(default) or 'bend'}), rest_directions ((J,3) rest bone directions, e.g. Blender bone "
          "head->tail, aligning joints with nothing mapped below), scale_root_by_legs (root "
          "translation scaled by leg length relative to SMPL's), in_place (from_smpl keeps the "
          "pelvis at its rest place horizontally), parent_overrides ({rig joint: the rig joint it "
          "moves with}, for bones a constraint makes copy another's transform).")
      .def(
          "to_smpl",
          [](const Retarget& r, double fps, const DoubleArray& root_positions,
             const DoubleArray& local_rotations) {
            const RigMotion motion = motion_from(r, fps, root_positions, local_rotations);
            py::gil_scoped_release release;
            return r.to_smpl(motion);
          },
          py::arg("fps"), py::arg("root_positions"), py::arg("local_rotations"),
          "Clip from the rig's motion: root positions (T,3) and local rotations relative to "
          "rest (T,J,3,3), Blender's pose-bone convention.")
      .def(
          "from_smpl",
          [](const Retarget& r, const Clip& clip) {
            RigMotion motion;
            {
              py::gil_scoped_release release;
              motion = r.from_smpl(clip);
            }
            const ssize_t T = motion.frames(), J = r.rig().size();
            return py::make_tuple(vec3_array(motion.root_positions, {T, 3}),
                                  mat3_array(motion.local_rotations, {T, J, 3, 3}));
          },
          py::arg("clip"), "(root_positions (T,3), local_rotations (T,J,3,3)) for a Clip")
      .def(
          "rig_pose",
          [](const Retarget& r, double fps, const DoubleArray& root_positions,
             const DoubleArray& local_rotations, int frame) {
            const WorldPose pose =
                r.rig_pose(motion_from(r, fps, root_positions, local_rotations), frame);
            const ssize_t J = r.rig().size();
            return py::make_tuple(mat3_array(pose.rotations, {J, 3, 3}),
                                  vec3_array(pose.positions, {J, 3}));
          },
          py::arg("fps"), py::arg("root_positions"), py::arg("local_rotations"), py::arg("frame"),
          "The rig's forward kinematics at one frame: (world rotations (J,3,3), positions (J,3)).")
      .def("rig_joint", &Retarget::rig_joint, py::arg("smpl_joint"),
           "Index of the rig joint driving SMPL joint `smpl_joint`, or -1.")
      .def(
          "alignment",
          [](const Retarget& r, int j) {
            if (j < 0 || j >= kSmplJointCount)
              throw Error("alignment: SMPL joint index out of range");
            return mat3_array({r.alignment(j)}, {3, 3});
          },
          py::arg("smpl_joint"))
      .def("mapped_smpl_joints", &Retarget::mapped_smpl_joints)
      .def("unmapped_smpl_joints", &Retarget::unmapped_smpl_joints,
           "SMPL joints no rig joint drives (to_smpl leaves them at rest; from_smpl writes nothing "
           "for them)")
      .def("folded_smpl_joints", &Retarget::folded_smpl_joints,
           "Mapped SMPL joints into which the bend of skipped SMPL joints below is folded")
      .def("position_joint", &Retarget::position_joint, py::arg("smpl_joint"))
      .def("chain", &Retarget::chain, py::arg("smpl_joint"),
           "Indices of the rig joints after the driving one that share SMPL joint `smpl_joint`'s "
           "rotation")
      .def_property_readonly("root_scale", &Retarget::root_scale,
                             "Rig leg length / SMPL leg length (1 unless scale_root_by_legs)")
      .def_property_readonly("rig_names", [](const Retarget& r) { return r.rig().names; })
      .def_property_readonly("joints", [](const Retarget& r) { return r.rig().size(); });
}

}  // namespace dancelm::python
