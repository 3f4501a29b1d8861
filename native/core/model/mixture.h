// The frame model's per-channel output distribution over the bins
// (scripts/dancelm_tools/frame_model.py bin_log_probs): a mixture of K logistics discretised over
// bins [b, b+1) of the bin index, the edge bins taking the tails, optionally plus free logits (then
// renormalised). Computed in double: tail log-probabilities reach the hundreds, where float
// rounding alone would exceed the parity tolerance; only the bounded transcendental terms of
// bin_log_probs are float SIMD (kernels::logistic_mixture_log_probs).
#pragma once

namespace dancelm {

constexpr double kLogScaleMin = -5.0, kLogScaleMax = 6.0;

struct MixtureHead {
  int components = 0;  // K; 0: no mixture
  int bins = 0;
};

// log P(b) of every bin b < bins into out (double[bins]). raw: 3K head outputs (weight
// logits, location offsets in base scales, log-scale offsets) or null; logits: bins free
// logits or null; mu: the channel's linear location (bin units); log_scale: its base scale.
void bin_log_probs(const MixtureHead& head, const float* raw, const float* logits, double mu,
                   double log_scale, double* out);

// log P(target) only (scoring without free logits: K evaluations instead of K x bins).
double bin_log_prob(const MixtureHead& head, const float* raw, double mu, double log_scale,
                    int target);

}  // namespace dancelm
