// PROVISIONAL stand-in (format branch) until the contact rule's own floor.h lands on main:
// the clip's floor height in metres.
#pragma once
#include "clip.h"

namespace dancelm {

double clip_floor(const Clip& clip);

}  // namespace dancelm
