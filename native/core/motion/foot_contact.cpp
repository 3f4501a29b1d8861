// Foot contact labels (foot_contact.h; docs/TRAINING.md, "Floor and foot contact").
#include "motion/foot_contact.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "base/error.h"

namespace dancelm {

std::vector<uint8_t> foot_contact(const FootTrack& track, double floor, const ContactRule& rule) {
  if (!std::isfinite(floor)) throw Error("foot_contact: the floor is NaN or infinite");
  if (!(rule.enter_height <= rule.exit_height) || !(rule.enter_speed <= rule.exit_speed))
    throw Error("foot_contact: the enter thresholds must not exceed the exit thresholds");
  const int T = track.frames;
  const int min_frames = std::max(1, static_cast<int>(std::lround(rule.min_seconds * track.fps)));
  std::vector<uint8_t> out(static_cast<size_t>(T) * kFeet, 0);
  for (int f = 0; f < kFeet; ++f) {
    bool planted = false;
    for (int t = 0; t < T; ++t) {
      const double height = track.low_at(t, f) - floor, speed = track.speed_at(t, f);
      if (!std::isfinite(height) || !std::isfinite(speed))
        throw Error("foot_contact: frame " + std::to_string(t) + " has a NaN or infinite foot");
      planted = planted ? (height < rule.exit_height && speed < rule.exit_speed)
                        : (height < rule.enter_height && speed < rule.enter_speed);
      out[static_cast<size_t>(t) * kFeet + f] = planted ? 1 : 0;
    }
    // Phases too short to be a step are flicker: drop them.
    for (int t = 0; t < T;) {
      if (!out[static_cast<size_t>(t) * kFeet + f]) {
        ++t;
        continue;
      }
      int end = t;
      while (end < T && out[static_cast<size_t>(end) * kFeet + f]) ++end;
      if (end - t < min_frames)
        for (int u = t; u < end; ++u) out[static_cast<size_t>(u) * kFeet + f] = 0;
      t = end;
    }
  }
  return out;
}

std::vector<uint8_t> foot_contact(const Clip& clip, const ContactRule& rule) {
  const FootTrack track = foot_track(clip);
  return foot_contact(track, floor_of_track(track), rule);
}

}  // namespace dancelm
