// What every harness demands of a refusal: it is a dancelm::Error (any other exception
// escapes LLVMFuzzerTestOneInput and libFuzzer reports it as a crash) and its message says
// which input it is about. A refusal that does not name its input is a finding too.
#pragma once
#include <cstdio>
#include <cstdlib>
#include <string>

#include "base/error.h"

namespace dancelm::fuzz {

// Aborts (libFuzzer saves the input) when `error`'s message does not start with `prefix`.
inline void expect_message_starts_with(const Error& error, const std::string& prefix) {
  const std::string message = error.what();
  if (message.compare(0, prefix.size(), prefix) == 0) return;
  std::fprintf(
      stderr, "refusal without the input's name: expected a message starting with '%s', got '%s'\n",
      prefix.c_str(), message.c_str());
  std::abort();
}

// Aborts with `what` when a property the harness checks does not hold.
[[noreturn]] inline void finding(const std::string& what) {
  std::fprintf(stderr, "property violated: %s\n", what.c_str());
  std::abort();
}

}  // namespace dancelm::fuzz
