// The exception a cancelled generation or scoring run ends with (generate.h, score.h).
#pragma once
#include <stdexcept>

namespace dancelm {

// Thrown when a run is cancelled; no partial result is returned.
struct Cancelled : std::runtime_error {
  Cancelled() : std::runtime_error("generation cancelled") {}
};

}  // namespace dancelm
