// PROVISIONAL stand-in (format branch) with the signature of the contact rule's own
// foot_contact.h, until that lands on main.
#pragma once
#include <cstdint>
#include <vector>

#include "clip.h"

namespace dancelm {

// Labels, frames * 2 (frame-major, left then right), 0 or 1.
std::vector<uint8_t> foot_contact(const Clip& clip);

}  // namespace dancelm
