// Foot contact labels: per frame and foot, 1 while the foot is planted on the floor, from
// its low point's height above the floor and its speed (floor.h), with hysteresis against
// flicker (docs/TRAINING.md, "Floor and foot contact"). The tokenizer's contact channels,
// the evaluation's skating figures and the add-on's contact properties all use this rule.
#pragma once
#include <cstdint>
#include <vector>

#include "motion/floor.h"

namespace dancelm {

// The rule's thresholds (measured on the CMU and AIST++ takes, docs/TRAINING.md). A foot
// lands when its low point is under enter_height above the floor and it moves slower than
// enter_speed; it stays planted until it rises over exit_height or moves faster than
// exit_speed. Contact phases shorter than min_seconds are dropped (2 frames at 30 fps).
struct ContactRule {
  double enter_height = 0.05;
  double exit_height = 0.08;
  double enter_speed = 0.30;
  double exit_speed = 0.60;
  double min_seconds = 0.06;
};

// Labels, frames * kFeet (frame-major, left then right), 0 or 1, against `floor`.
std::vector<uint8_t> foot_contact(const FootTrack& track, double floor,
                                  const ContactRule& rule = ContactRule());
// The same with the clip's own floor (clip_floor).
std::vector<uint8_t> foot_contact(const Clip& clip, const ContactRule& rule = ContactRule());

}  // namespace dancelm
