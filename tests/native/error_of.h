// A test helper shared by the native tests that check error messages.
#pragma once

#include <string>

#include "base/error.h"

namespace dancelm {

// The message of the dancelm::Error that `f` throws, or "" when it throws none.
template <typename F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace dancelm
