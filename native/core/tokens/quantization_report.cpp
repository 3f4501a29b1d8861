// The quantization report (docs/FORMAT.md 2.5): a clip's channel values against the
// centres of their bins, per joint and per root channel.
#include "tokens/quantization_report.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

namespace dancelm {

namespace {
constexpr double kDegrees = 180.0 / 3.14159265358979323846;
}  // namespace

QuantizationReport quantization_report(const Tokenizer& tok, const Clip& clip) {
  const TokenizerSpec& spec = tok.spec();
  const std::vector<double> values = tok.channel_values(clip);
  const int C = tok.channels();
  const int T = static_cast<int>(values.size() / C);
  const int first_root_channel = spec.root_channel_offset();  // after the contact channels
  const int first_joint_channel = spec.joint_channel_offset();
  QuantizationReport report;
  report.frames = T;
  report.tokens = tok.prefix_length() + T * (C + 1);
  std::vector<double> decoded(values.size());
  size_t clamped = 0;
  size_t counted = 0;  // contact labels are exact and not counted
  for (size_t k = 0; k < values.size(); ++k) {
    const int c = static_cast<int>(k % C);
    decoded[k] = tok.bin_centre(c, tok.bin_of(c, values[k]));
    if (c < first_root_channel) continue;
    ++counted;
    if (values[k] < spec.channels[c].lo || values[k] > spec.channels[c].hi) ++clamped;
  }
  report.clamped_fraction = counted == 0 ? 0.0 : static_cast<double>(clamped) / counted;
  double sum_all = 0.0;
  for (int c = first_root_channel; c < first_joint_channel; ++c) {
    const bool heading = c == first_root_channel;
    ChannelError e{spec.channels[c].name, heading ? "deg" : "m", 0.0, 0.0};
    const double scale = heading ? kDegrees : 1.0;
    for (int t = 0; t < T; ++t) {
      const double err = std::abs(values[t * C + c] - decoded[t * C + c]) * scale;
      e.mean_abs += err / std::max(T, 1);
      e.max_abs = std::max(e.max_abs, err);
    }
    report.root.push_back(e);
  }
  for (size_t jk = 0; jk < spec.joints.size(); ++jk) {
    JointError e;
    e.joint = spec.joints[jk];
    const int c0 = first_joint_channel + 3 * static_cast<int>(jk);
    for (int c = c0; c < c0 + 3; ++c) {
      const auto& r = spec.channels[c];
      e.half_bin_deg = std::max(e.half_bin_deg, 0.5 * (r.hi - r.lo) / spec.bins * kDegrees);
    }
    for (int t = 0; t < T; ++t) {
      for (int c = c0; c < c0 + 3; ++c) {
        const double v = values[t * C + c];
        const double err = std::abs(v - decoded[t * C + c]) * kDegrees;
        e.mean_abs_deg += err;
        e.max_abs_deg = std::max(e.max_abs_deg, err);
        if (v >= spec.channels[c].lo && v <= spec.channels[c].hi)
          e.max_abs_in_range_deg = std::max(e.max_abs_in_range_deg, err);
      }
      const Vec3 a(values[t * C + c0], values[t * C + c0 + 1], values[t * C + c0 + 2]);
      const Vec3 b(decoded[t * C + c0], decoded[t * C + c0 + 1], decoded[t * C + c0 + 2]);
      e.mean_angle_deg +=
          rotation_angle_between(axis_angle_to_matrix(a), axis_angle_to_matrix(b)) * kDegrees;
    }
    sum_all += e.mean_abs_deg;
    e.mean_abs_deg /= std::max(3 * T, 1);
    e.mean_angle_deg /= std::max(T, 1);
    report.max_abs_error_deg = std::max(report.max_abs_error_deg, e.max_abs_deg);
    report.max_abs_in_range_error_deg =
        std::max(report.max_abs_in_range_error_deg, e.max_abs_in_range_deg);
    report.per_joint.push_back(e);
  }
  report.mean_abs_error_deg = sum_all / std::max<size_t>(3 * T * spec.joints.size(), 1);
  return report;
}

std::string QuantizationReport::to_json() const {
  nlohmann::ordered_json j;
  j["frames"] = frames;
  j["tokens"] = tokens;
  j["mean_abs_error_deg"] = mean_abs_error_deg;
  j["max_abs_error_deg"] = max_abs_error_deg;
  j["max_abs_in_range_error_deg"] = max_abs_in_range_error_deg;
  j["clamped_fraction"] = clamped_fraction;
  j["per_joint"] = nlohmann::ordered_json::object();
  for (const auto& e : per_joint)
    j["per_joint"][e.joint] = {{"mean_abs_error_deg", e.mean_abs_deg},
                               {"max_abs_error_deg", e.max_abs_deg},
                               {"max_abs_in_range_error_deg", e.max_abs_in_range_deg},
                               {"half_bin_deg", e.half_bin_deg},
                               {"mean_angle_error_deg", e.mean_angle_deg}};
  j["root"] = nlohmann::ordered_json::object();
  for (const auto& e : root)
    j["root"][e.channel] = {
        {"unit", e.unit}, {"mean_abs_error", e.mean_abs}, {"max_abs_error", e.max_abs}};
  return j.dump();
}

}  // namespace dancelm
