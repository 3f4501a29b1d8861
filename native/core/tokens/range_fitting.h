// Fitting a tokenizer spec's channel ranges to a corpus (docs/FORMAT.md 2.3).
#pragma once
#include <vector>

#include "motion/clip.h"
#include "tokens/tokenizer_spec.h"

namespace dancelm {

// `base` with each channel's range set to the `percentile` and 100 - `percentile`
// percentiles of its values over the clips (widened when degenerate). Throws
// dancelm::Error for a percentile outside [0, 50) and for no clips or no frames.
TokenizerSpec fit_channel_ranges(const TokenizerSpec& base, const std::vector<Clip>& clips,
                                 double percentile = 0.1);

}  // namespace dancelm
