#include "generate/sampler.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "base/error.h"
#include "kernels/kernels.h"

namespace dancelm {

namespace {

uint64_t splitmix64(uint64_t& x) {
  uint64_t z = (x += 0x9e3779b97f4a7c15ull);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

bool better(const Candidate& a, const Candidate& b) {
  return a.logit > b.logit || (a.logit == b.logit && a.id < b.id);
}

}  // namespace

void SamplingParams::validate() const {
  check_setting("temperature", temperature);
  check_setting("top_k", top_k);
  check_setting("top_p", top_p);
}

Rng::Rng(uint64_t seed) {
  for (auto& s : s_) s = splitmix64(seed);
}

uint64_t Rng::next() {
  const uint64_t result = rotl(s_[1] * 5, 7) * 9;
  const uint64_t t = s_[1] << 17;
  s_[2] ^= s_[0];
  s_[3] ^= s_[1];
  s_[1] ^= s_[2];
  s_[0] ^= s_[3];
  s_[2] ^= t;
  s_[3] = rotl(s_[3], 45);
  return result;
}

double Rng::uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }

uint64_t variation_seed(uint64_t seed, int variation) {
  uint64_t x = seed ^ (0xd1b54a32d192ed03ull * static_cast<uint64_t>(variation + 1));
  return splitmix64(x);
}

std::vector<Candidate> grammar_candidates(const float* logits, int allowed_begin, int allowed_end) {
  std::vector<Candidate> c;
  c.reserve(std::max(0, allowed_end - allowed_begin));
  // A NaN logit (a broken network's) is a candidate never drawn: the sorts of top-k and
  // top-p need an order, and NaN has none.
  for (int id = allowed_begin; id < allowed_end; ++id)
    c.push_back({id, std::isnan(logits[id]) ? -HUGE_VALF : logits[id]});
  if (c.empty()) throw Error("sampler: the grammar allows no token here");
  return c;
}

void apply_temperature(std::vector<Candidate>& c, double temperature) {
  // Below about 3e-39, 1 / temperature is no float: as 0, greedy (scaled, the logits would
  // become infinities and NaN).
  if (temperature <= 0 || !std::isfinite(static_cast<float>(1.0 / temperature))) {
    auto best = *std::min_element(c.begin(), c.end(), better);
    c.assign(1, best);
    return;
  }
  if (temperature == 1.0) return;
  const float inv = static_cast<float>(1.0 / temperature);
  for (auto& x : c) x.logit *= inv;
}

void apply_top_k(std::vector<Candidate>& c, int k) {
  if (k <= 0 || k >= static_cast<int>(c.size())) return;
  std::partial_sort(c.begin(), c.begin() + k, c.end(), better);
  c.resize(k);
}

void apply_top_p(std::vector<Candidate>& c, double p) {
  if (p >= 1.0 || c.size() <= 1) return;
  std::sort(c.begin(), c.end(), better);
  const double top = c.front().logit;
  double total = 0.0;
  for (const auto& x : c) total += std::exp(x.logit - top);
  double cumulative = 0.0;
  size_t keep = 0;
  while (keep < c.size()) {
    cumulative += std::exp(c[keep].logit - top) / total;
    ++keep;
    if (cumulative >= p) break;
  }
  c.resize(keep);
}

int draw(const std::vector<Candidate>& c, Rng& rng) {
  if (c.size() == 1) return c.front().id;
  float top = c.front().logit;
  for (const auto& x : c) top = std::max(top, x.logit);
  // The weights e^(logit - top) once, vectorised (the draw's cost at 256 bins was the
  // exponentials); summed in double in candidate order.
  thread_local std::vector<float> weight;
  weight.resize(c.size());
  for (size_t i = 0; i < c.size(); ++i) weight[i] = c[i].logit - top;
  kernels::exp_in_place(weight.data(), static_cast<long>(weight.size()));
  double total = 0.0;
  for (const float w : weight) total += w;
  const double u = rng.uniform() * total;
  double cumulative = 0.0;
  for (size_t i = 0; i < c.size(); ++i) {
    cumulative += weight[i];
    if (u < cumulative) return c[i].id;
  }
  return c.back().id;  // u within rounding of the total
}

int sample_candidates(std::vector<Candidate> c, const SamplingParams& params, Rng& rng) {
  apply_temperature(c, params.temperature);
  apply_top_k(c, params.top_k);
  apply_top_p(c, params.top_p);
  return draw(c, rng);
}

int sample_token(const float* logits, int allowed_begin, int allowed_end,
                 const SamplingParams& params, Rng& rng) {
  return sample_candidates(grammar_candidates(logits, allowed_begin, allowed_end), params, rng);
}

std::vector<Candidate> channel_candidates(const double* lc, const double* lu, int bins,
                                          double scale) {
  std::vector<Candidate> c;
  c.reserve(bins);
  if (!lu || scale == 1.0) {
    for (int b = 0; b < bins; ++b)
      if (std::isfinite(lc[b])) c.push_back({b, static_cast<float>(lc[b])});
    return c;
  }
  // Mixed in double, then renormalised over the allowed bins, so that temperature, top-k and
  // top-p see log-probabilities as without guidance.
  thread_local std::vector<double> mixed;
  mixed.resize(bins);
  double top = -std::numeric_limits<double>::infinity();
  for (int b = 0; b < bins; ++b) {
    if (!std::isfinite(lc[b])) continue;
    // An unconditional -inf (or NaN) would make the mix +inf or NaN: that bin goes unguided.
    mixed[b] = std::isfinite(lu[b]) ? lu[b] + scale * (lc[b] - lu[b]) : lc[b];
    if (!std::isfinite(mixed[b])) mixed[b] = lc[b];  // a huge scale's overflow, likewise
    top = std::max(top, mixed[b]);
  }
  double total = 0.0;
  for (int b = 0; b < bins; ++b)
    if (std::isfinite(lc[b])) total += std::exp(mixed[b] - top);
  const double log_total = top + std::log(total);
  for (int b = 0; b < bins; ++b)
    if (std::isfinite(lc[b])) c.push_back({b, static_cast<float>(mixed[b] - log_total)});
  return c;
}

}  // namespace dancelm
