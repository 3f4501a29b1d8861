// How much a tokenizer's quantization loses on a clip (docs/FORMAT.md 2.5): errors of the
// bin centres against the channel values, per joint in degrees and per root channel, and
// the fraction of values clamped to a channel's range.
#pragma once
#include <string>
#include <vector>

#include "motion/clip.h"
#include "tokens/tokenizer.h"

namespace dancelm {

struct JointError {
  std::string joint;
  double mean_abs_deg = 0.0;  // over its channels and frames
  double max_abs_deg = 0.0;
  double max_abs_in_range_deg = 0.0;  // over values inside [lo, hi] only
  double half_bin_deg = 0.0;          // the largest half bin width of its channels
  double mean_angle_deg = 0.0;        // geodesic angle between original and decoded
};

struct ChannelError {
  std::string channel;  // a root channel
  std::string unit;     // "deg" for the heading change, "m" for the others
  double mean_abs = 0.0;
  double max_abs = 0.0;
};

struct QuantizationReport {
  int frames = 0;
  int tokens = 0;
  double mean_abs_error_deg = 0.0;
  double max_abs_error_deg = 0.0;
  double max_abs_in_range_error_deg = 0.0;
  double clamped_fraction = 0.0;  // values outside [lo, hi]
  std::vector<JointError> per_joint;
  std::vector<ChannelError> root;  // empty when the spec has no root channels
  std::string to_json() const;
};

QuantizationReport quantization_report(const Tokenizer& tokenizer, const Clip& clip);

}  // namespace dancelm
