// One exception type for every bad input the native code meets. It derives from
// std::invalid_argument, which pybind11 turns into Python's ValueError, and the CLI prints
// its message on one line and exits with code 2.
#pragma once
#include <stdexcept>
#include <string>

namespace dancelm {

struct Error : std::invalid_argument {
  explicit Error(const std::string& message) : std::invalid_argument(message) {}
};

}  // namespace dancelm
