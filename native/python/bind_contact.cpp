// Binding of the floor rule and the foot contact labels (native/core/motion/floor.h,
// foot_contact.h): clip_floor, floor_of_series, foot_track, foot_contact, and the rules'
// constants as FLOOR_RULE and CONTACT_RULE. Clips cross as the Clip class of bind_core.cpp.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <optional>
#include <string>

#include "base/error.h"
#include "bindings.h"
#include "motion/foot_contact.h"
#include "numpy_convert.h"

namespace dancelm::python {

namespace {

py::array_t<double> per_foot(const std::vector<double>& values, int frames) {
  py::array_t<double> out({static_cast<ssize_t>(frames), static_cast<ssize_t>(kFeet)});
  std::copy(values.begin(), values.end(), out.mutable_data());
  return out;
}

std::vector<double> doubles(const DoubleArray& a, const std::string& field) {
  if (a.ndim() != 1) throw Error(field + ": expected a 1-D array");
  return std::vector<double>(a.data(), a.data() + a.size());
}

}  // namespace

void bind_contact(py::module_& m) {
  const FloorRule floor_rule;
  py::dict fr;
  fr["still_speed_m_s"] = floor_rule.still_speed;
  fr["band_m"] = floor_rule.band;
  fr["glitch_seconds"] = floor_rule.glitch_seconds;
  m.attr("FLOOR_RULE") = fr;
  const ContactRule contact_rule;
  py::dict cr;
  cr["enter_height_m"] = contact_rule.enter_height;
  cr["exit_height_m"] = contact_rule.exit_height;
  cr["enter_speed_m_s"] = contact_rule.enter_speed;
  cr["exit_speed_m_s"] = contact_rule.exit_speed;
  cr["min_seconds"] = contact_rule.min_seconds;
  m.attr("CONTACT_RULE") = cr;

  m.def(
      "clip_floor", [](const Clip& clip) { return clip_floor(clip); }, py::arg("clip"),
      "The floor of a clip (world height, metres, SMPL's Y up), by the one floor rule "
      "(docs/TRAINING.md, 'Floor and foot contact'): the median low point of the supporting "
      "foot over the frames where it is still and near the lowest; a clip with no such frame "
      "(a jump) gets its glitch-proof lowest.");
  m.def(
      "floor_of_series",
      [](const DoubleArray& lowest, const DoubleArray& speed, double fps) {
        return floor_of_series(doubles(lowest, "lowest"), doubles(speed, "speed"), fps);
      },
      py::arg("lowest"), py::arg("speed"), py::arg("fps"),
      "The same floor rule over any body's support points: per frame the lowest point's "
      "height `lowest` (T,) and its speed `speed` (T,) in m/s (a rig's lowest bone in "
      "Blender, say).");
  m.def(
      "foot_track",
      [](const Clip& clip) {
        const FootTrack t = foot_track(clip);
        return py::make_tuple(per_foot(t.low, t.frames), per_foot(t.speed, t.frames));
      },
      py::arg("clip"),
      "(low, speed), each (T, 2) for the left and right foot: the height of the foot's low "
      "point (the lower of the toe and the ankle less its rest height above the toe) and the "
      "foot's speed in m/s (the slower of ankle and toe).");
  m.def(
      "foot_contact",
      [](const Clip& clip, std::optional<double> floor) {
        const FootTrack t = foot_track(clip);
        const std::vector<uint8_t> labels = foot_contact(t, floor ? *floor : floor_of_track(t));
        py::array_t<uint8_t> out({static_cast<ssize_t>(t.frames), static_cast<ssize_t>(kFeet)});
        std::copy(labels.begin(), labels.end(), out.mutable_data());
        return out;
      },
      py::arg("clip"), py::arg("floor") = py::none(),
      "(T, 2) uint8: 1 where the left / right foot is planted on the floor (the clip's own "
      "floor, clip_floor, unless given), by the one contact rule with hysteresis "
      "(CONTACT_RULE; docs/TRAINING.md).");
}

}  // namespace dancelm::python
