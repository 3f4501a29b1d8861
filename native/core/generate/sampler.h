// The sampling chain, one small step per function, applied to the logits of
// one sampled position of one variation:
//   candidates (the grammar mask; for a frame model's channel, channel_candidates with its
//   guidance) -> temperature -> top-k -> top-p -> draw with the variation's own seeded
//   generator.
// Candidates carry (id, logit); each step narrows or rescales them. A forced token (a
// controlled channel's) never comes here: the generation loops write it without sampling.
#pragma once
#include <cstdint>
#include <vector>

#include "generate/sampling_settings.h"

namespace dancelm {

struct SamplingParams {
  // Defaults and limits: sampling_settings.h.
  double temperature = sampling_defaults::kTemperature;  // 0: greedy (the most likely token)
  int top_k = sampling_defaults::kTopK;                  // 0: off
  double top_p = sampling_defaults::kTopP;               // 1: off
  // Throws dancelm::Error naming the parameter when out of range (check_setting).
  void validate() const;
};

// xoshiro256** seeded through splitmix64: the same sequence on every platform and compiler
// (std::mt19937 is, but std's distributions are not, so the draw below is our own).
class Rng {
 public:
  explicit Rng(uint64_t seed);
  uint64_t next();
  double uniform();  // [0, 1), 53 random bits
 private:
  uint64_t s_[4];
};

// The seed of variation v of a request seeded with `seed`: distinct streams per variation,
// and variation 0 of seed S is the same whether 1 or 8 variations are asked for.
uint64_t variation_seed(uint64_t seed, int variation);

struct Candidate {
  int id;
  float logit;
};

// Grammar mask: the candidates are the ids in [allowed_begin, allowed_end).
std::vector<Candidate> grammar_candidates(const float* logits, int allowed_begin, int allowed_end);
// Temperature > 0 divides the logits; temperature 0 keeps only the best candidate.
void apply_temperature(std::vector<Candidate>& c, double temperature);
// Keeps the k best (ties: the lower id first); k <= 0 keeps all.
void apply_top_k(std::vector<Candidate>& c, int k);
// Keeps the smallest set of best candidates whose probability reaches p (at least one).
void apply_top_p(std::vector<Candidate>& c, double p);
// Draws one id from the softmax of the candidates with one uniform number from rng.
int draw(const std::vector<Candidate>& c, Rng& rng);

// The whole chain for one sampled (not forced) position.
int sample_token(const float* logits, int allowed_begin, int allowed_end,
                 const SamplingParams& params, Rng& rng);
// The chain after the grammar: temperature, top-k, top-p, draw.
int sample_candidates(std::vector<Candidate> candidates, const SamplingParams& params, Rng& rng);

// A frame model channel's log-probabilities over the bins (double[bins], -inf where the
// grammar allows nothing: a contact channel's inner bins), as sampling logits:
// without guidance (unconditioned null or scale 1) the conditioned ones; with it, classifier-
// free guidance log_softmax(l_u + s (l_c - l_u)) over the allowed bins (docs/FORMAT.md 5.2).
// Candidates: the allowed bins with a finite probability, in bin order; an unconditional
// value that is not finite leaves its bin unguided. Empty when no bin is finite (a broken
// network's NaN): the caller refuses.
std::vector<Candidate> channel_candidates(const double* conditioned, const double* unconditioned,
                                          int bins, double scale);

}  // namespace dancelm
