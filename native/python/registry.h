// Each binding file registers the function that adds its classes and functions to the
// module, so parts of the native code can be bound in files of their own without one
// central list. Lower `order` binds first (types before the functions that use them in
// default arguments).
#pragma once
#include <pybind11/pybind11.h>

#include <functional>
#include <utility>
#include <vector>

namespace dancelm::python {

using Binder = void (*)(pybind11::module_&);

std::vector<std::pair<int, Binder>>& binders();

struct RegisterBinding {
  RegisterBinding(int order, Binder binder) { binders().emplace_back(order, binder); }
};

}  // namespace dancelm::python
