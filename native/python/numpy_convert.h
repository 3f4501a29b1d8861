// Conversions between numpy arrays and the native types, shared by the binding files.
// Shapes are checked here so a wrong array gives a ValueError naming the field.
#pragma once
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <string>
#include <vector>

#include "motion/clip.h"
#include "tokens/tokenizer.h"

namespace dancelm::python {

namespace py = pybind11;
using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;
using IntArray = py::array_t<int, py::array::c_style | py::array::forcecast>;

std::vector<Vec3> vec3_rows(const DoubleArray& array, const std::string& field);
py::array_t<double> vec3_array(const std::vector<Vec3>& rows, const std::vector<ssize_t>& shape);
Clip make_clip(double fps, const DoubleArray& trans, const DoubleArray& rotations);
std::vector<int> int_list(const IntArray& ids, const std::string& field);
Conditions conditions_from(const py::object& mapping);
RootState root_state_from(const py::object& start);
// Parses a JSON string with Python's json module (reports go back to Python as dicts).
py::object json_loads(const std::string& text);

}  // namespace dancelm::python
