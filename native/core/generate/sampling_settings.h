// The sampling settings, defined once: name, kind, default, limits and a one-line description
// of every setting a generation request takes. SamplingParams and GenerateRequest take their
// defaults from the constants below; the binding exports the table as
// dancelm_native.SAMPLING_SETTINGS (the add-on's core/params.py and the shot lists read it
// from there), and `dancelm generate` builds its options' defaults and help from it.
// A new setting is added here, once.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace dancelm {

namespace sampling_defaults {
constexpr double kTemperature = 1.0;  // 0: greedy
constexpr int kTopK = 0;              // 0: off
constexpr double kTopP = 1.0;         // 1: off
constexpr uint64_t kSeed = 0;
constexpr int kVariations = 1;
constexpr int kMaxVariations = 64;  // variations decoded together in one request
// Classifier-free guidance (docs/FORMAT.md 5.2): 1 is none; a request that leaves it out
// gets the model file's recommended value (sampling_defaults.guidance), else this.
constexpr double kGuidance = 1.0;
constexpr double kGuidanceMin = 0.0, kGuidanceMax = 10.0;
// The contact step (docs/TRAINING.md, "The contact step"): on by default for models with
// contact channels; a request that leaves it out gets it exactly there.
constexpr bool kFeetOnFloor = true;
}  // namespace sampling_defaults

// kBool: 0 or 1 (false, true); the CLI takes --NAME and --no-NAME.
enum class SettingKind { kInt, kFloat, kBool };

struct SamplingSetting {
  std::string name;  // the keyword of Model.generate and the field of job.Settings
  std::string cli;   // the `dancelm generate` option, without the leading dashes
  SettingKind kind;
  double default_value;
  double min;                  // the lowest value accepted (-inf: none)
  double max;                  // the highest value accepted (+inf: none)
  bool min_exclusive = false;  // (min, ...]: min itself is refused
  std::string description;
};

// Every setting, in the order a user interface lists them.
const std::vector<SamplingSetting>& sampling_settings();
// The setting called `name`; throws dancelm::Error for an unknown name.
const SamplingSetting& sampling_setting(const std::string& name);
// Throws dancelm::Error naming the setting, its range and the value when `value` is outside
// the setting's limits (or not finite).
void check_setting(const std::string& name, double value);

}  // namespace dancelm
