// Fitting a spec's channel ranges to a corpus (docs/FORMAT.md 2.3): percentiles of each
// channel's values over every clip.
#include "tokens/range_fitting.h"

#include <algorithm>
#include <cmath>

#include "base/error.h"
#include "tokens/tokenizer.h"

namespace dancelm {

TokenizerSpec fit_channel_ranges(const TokenizerSpec& base, const std::vector<Clip>& clips,
                                 double percentile) {
  if (!(percentile >= 0.0 && percentile < 50.0))
    throw Error("fit: percentile must be in [0, 50), got " + std::to_string(percentile));
  if (clips.empty()) throw Error("fit: no clips to fit the channel ranges on");
  const Tokenizer tokenizer(base);
  const int C = tokenizer.channels();
  std::vector<std::vector<double>> per_channel(C);
  for (size_t i = 0; i < clips.size(); ++i) {
    const std::vector<double> values = tokenizer.channel_values(clips[i]);
    for (size_t k = 0; k < values.size(); ++k) per_channel[k % C].push_back(values[k]);
  }
  TokenizerSpec spec = base;
  // Contact channels keep their fixed range [0, 1].
  for (int c = base.root_channel_offset(); c < C; ++c) {
    auto& v = per_channel[c];
    if (v.empty()) throw Error("fit: the clips have no frames");
    const auto at = [&](double q) {
      const size_t k =
          std::min(v.size() - 1, static_cast<size_t>(std::floor(q / 100.0 * (v.size() - 1) + 0.5)));
      std::nth_element(v.begin(), v.begin() + k, v.end());
      return v[k];
    };
    double lo = at(percentile), hi = at(100.0 - percentile);
    if (hi - lo < 1e-4) {  // a channel that never moves (the pelvis's vertical tilt axis)
      const double mid = 0.5 * (lo + hi);
      lo = mid - 1e-3;
      hi = mid + 1e-3;
    }
    spec.channels[c].lo = lo;
    spec.channels[c].hi = hi;
  }
  spec.validate("fitted tokenizer spec");
  return spec;
}

}  // namespace dancelm
