#include "numpy_convert.h"

#include <pybind11/stl.h>

#include "base/error.h"

namespace dancelm::python {

std::vector<Vec3> vec3_rows(const DoubleArray& array, const std::string& field) {
  const auto info = array.request();
  if (info.ndim < 1 || info.shape.back() != 3)
    throw Error(field + ": expected an array whose last axis has 3 values");
  const size_t n = static_cast<size_t>(array.size() / 3);
  const double* data = array.data();
  std::vector<Vec3> rows(n);
  for (size_t k = 0; k < n; ++k) rows[k] = Vec3(data[3 * k], data[3 * k + 1], data[3 * k + 2]);
  return rows;
}

py::array_t<double> vec3_array(const std::vector<Vec3>& rows, const std::vector<ssize_t>& shape) {
  py::array_t<double> out(shape);
  double* data = out.mutable_data();
  for (size_t k = 0; k < rows.size(); ++k)
    for (int i = 0; i < 3; ++i) data[3 * k + i] = rows[k][i];
  return out;
}

Clip make_clip(double fps, const DoubleArray& trans, const DoubleArray& rotations) {
  const auto t = trans.request();
  const auto r = rotations.request();
  if (t.ndim != 2 || t.shape[1] != 3) throw Error("Clip: trans must have shape (T, 3)");
  if (!((r.ndim == 3 && r.shape[1] == kSmplJointCount && r.shape[2] == 3) ||
        (r.ndim == 2 && r.shape[1] == 3 * kSmplJointCount)))
    throw Error("Clip: rotations must have shape (T, 24, 3) or (T, 72)");
  if (r.shape[0] != t.shape[0])
    throw Error("Clip: trans has " + std::to_string(t.shape[0]) + " frames but rotations has " +
                std::to_string(r.shape[0]));
  Clip clip;
  clip.fps = fps;
  clip.trans = vec3_rows(trans, "Clip.trans");
  clip.rotations = vec3_rows(rotations, "Clip.rotations");
  validate_clip(clip, "Clip");
  return clip;
}

std::vector<int> int_list(const IntArray& ids, const std::string& field) {
  if (ids.ndim() != 1) throw Error(field + ": expected a 1-D sequence of token ids");
  return std::vector<int>(ids.data(), ids.data() + ids.size());
}

Conditions conditions_from(const py::object& mapping) {
  Conditions out;
  if (mapping.is_none()) return out;
  for (auto item : mapping.cast<py::dict>()) {
    if (item.second.is_none()) continue;
    out[py::str(item.first)] = py::str(item.second);
  }
  return out;
}

RootState root_state_from(const py::object& start) {
  if (start.is_none()) return RootState();
  auto values = start.cast<std::vector<double>>();
  if (values.size() != 3 && values.size() != 4)
    throw Error("start must be (heading, x, z) or (heading, x, z, floor)");
  return {values[0], values[1], values[2], values.size() == 4 ? values[3] : 0.0};
}

py::object json_loads(const std::string& text) {
  return py::module_::import("json").attr("loads")(text);
}

}  // namespace dancelm::python
