#include "generate/sampling_settings.h"

#include <cmath>
#include <limits>

#include "base/error.h"

namespace dancelm {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

std::string number(double v) {
  // Whole numbers print without a fraction ("64", not "64.000000").
  if (std::isfinite(v) && v == std::floor(v) && std::fabs(v) < 1e15)
    return std::to_string(static_cast<long long>(v));
  std::string s = std::to_string(v);
  while (!s.empty() && s.back() == '0') s.pop_back();
  if (!s.empty() && s.back() == '.') s.pop_back();
  return s;
}

std::string range_text(const SamplingSetting& s) {
  const bool has_min = std::isfinite(s.min), has_max = std::isfinite(s.max);
  if (has_min && has_max) {
    if (s.min_exclusive) return "in (" + number(s.min) + ", " + number(s.max) + "]";
    return "between " + number(s.min) + " and " + number(s.max);
  }
  if (has_min) return (s.min_exclusive ? "> " : ">= ") + number(s.min);
  if (has_max) return "<= " + number(s.max);
  return "finite";
}

}  // namespace

const std::vector<SamplingSetting>& sampling_settings() {
  using namespace sampling_defaults;
  static const std::vector<SamplingSetting> table = {
      {"temperature", "temperature", SettingKind::kFloat, kTemperature, 0.0, kInf, false,
       "Sharpens (below 1) or flattens (above 1) the model's choices; 0: always the most likely"},
      {"top_k", "top-k", SettingKind::kInt, kTopK, 0.0, kInf, false,
       "Sample from the k most likely tokens only; 0: off"},
      {"top_p", "top-p", SettingKind::kFloat, kTopP, 0.0, 1.0, true,
       "Sample from the most likely tokens that together reach this probability; 1: off"},
      {"seed", "seed", SettingKind::kInt, static_cast<double>(kSeed), 0.0, kInf, false,
       "Random seed; each variation has its own stream from it"},
      {"variations", "variations", SettingKind::kInt, kVariations, 1.0, kMaxVariations, false,
       "How many continuations to generate side by side"},
      {"guidance", "guidance", SettingKind::kFloat, kGuidance, kGuidanceMin, kGuidanceMax, false,
       "How strongly the dancer, genre, music and beats steer (classifier-free guidance); 1: "
       "none; left out, the model's recommended value"},
      {"feet_on_floor", "feet-on-floor", SettingKind::kBool, kFeetOnFloor ? 1.0 : 0.0, 0.0, 1.0,
       false,
       "Planted feet stay where they land, the root follows them (models with contact "
       "channels)"},
  };
  return table;
}

const SamplingSetting& sampling_setting(const std::string& name) {
  for (const auto& s : sampling_settings())
    if (s.name == name) return s;
  throw Error("unknown sampling setting '" + name + "'");
}

void check_setting(const std::string& name, double value) {
  const SamplingSetting& s = sampling_setting(name);
  const bool below = s.min_exclusive ? value <= s.min : value < s.min;
  const bool not_bool = s.kind == SettingKind::kBool && value != 0.0 && value != 1.0;
  if (!std::isfinite(value) || below || value > s.max || not_bool) {
    if (s.kind == SettingKind::kBool)
      throw Error(name + " must be true or false (1 or 0), got " + number(value));
    const std::string what =
        s.kind == SettingKind::kFloat && !std::isfinite(s.max) ? "a number " : "";
    throw Error(name + " must be " + what + range_text(s) + ", got " + number(value));
  }
}

}  // namespace dancelm
