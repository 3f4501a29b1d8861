// The native frame-level model (scripts/dancelm_tools/frame_model.py FrameLM is the reference; a
// parity test holds the two to 1e-4): a temporal BlockStack with one position per prefix token and
// per frame, and a channel-decoder BlockStack over the channels of the next frame, in the
// frame's order, with a per-channel output distribution (mixture.h) around a linear
// location path. Its pieces are the steps that generation and scoring chain:
//
//   temporal_tokens / temporal_frames   append positions to the temporal cache, and give
//                                       the final-LayerNorm outputs (the context of the
//                                       next frame)
//   DecodeRows::begin                   start predicting one frame for each of `rows`
//                                       (sequence, frame) pairs from their context and the
//                                       frames before them
//   DecodeRows::feed                    feed the decoder up to a position (the bins before
//                                       it must be known) and get that position's
//                                       distribution over the bins
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "kernels/kernels.h"
#include "model/block_stack.h"
#include "model/frame_config.h"
#include "model/mixture.h"

namespace dancelm {

class FrameModel;

// What the temporal inputs take beyond the tokens and bins (format version 3 options; null:
// none). cond: batch x n_embd rows added to every frame position (condition_embedding of each
// sequence's prefix; frame_conditions). beats: batch x n x kBeatFeatures, the beat features of
// the frame each new position predicts, zeros where it predicts none (beat_inputs).
struct TemporalExtras {
  const float* cond = nullptr;
  const float* beats = nullptr;
};

// Rows from which the per-row work of a decoder step (inputs, locations, the mixture's
// distributions, the draws) is split over the threads: a few microseconds a row, against a
// fork/join that costs microseconds on an idle machine and milliseconds when the cores are
// busy with other programs.
constexpr int kMinRowsPerThreadSplit = 16;

// One frame being predicted for each of `rows` independent rows (variations, or the frames
// of a clip being scored), all in the same channel order. Bins are in canonical channel
// order, -1 while unknown.
class DecodeRows {
 public:
  DecodeRows(const FrameModel& model, int rows, std::vector<int> order);
  int rows() const { return rows_; }
  const std::vector<int>& order() const { return order_; }
  // Starts a frame: ctx (rows x n_embd) the temporal outputs that predict it, history
  // (rows x linear_frames x channels bins, most recent frame first) or null where a row has
  // no frame before it (has_history[r] false; null means none has).
  void begin(const float* ctx, const int* history, const std::vector<bool>* has_history);
  // The bin of channel `channel` of row r becomes known (before feeding past its position).
  void set_bin(int r, int channel, int bin);
  int bin(int r, int channel) const { return bins_[static_cast<size_t>(r) * C_ + channel]; }
  // Feeds the decoder positions fed() .. position (inclusive); every channel at a position
  // before `position` must be known. Writes into log_probs (rows x bins, double) the
  // distribution of the channel at `position` (order()[position]) unless null.
  void feed(int position, double* log_probs);
  // Feeds every position and gives log p of each row's known bin at every channel
  // (rows x channels, canonical order); every bin must be known.
  void score_all(double* log_p);
  // A contact channel's distribution, written over a row's all-bin log-probabilities
  // (bins 0 and B-1 only, -inf elsewhere): the Bernoulli head of decoder output y, or the
  // ordinary head's restricted to those two bins and renormalised.
  void contact_distribution(int channel, const float* y, double* log_probs) const;
  int fed() const { return dec_.length(); }
  void set_threads(int threads) { dec_.set_threads(threads); }

 private:
  void channel_location(int r, int channel, double* mu_out) const;
  const FrameModel& model_;
  int rows_, C_;
  std::vector<int> order_, position_of_;
  KVCache dec_;
  std::vector<float> ctx_proj_;   // rows x dec_embd
  std::vector<double> hist_loc_;  // rows x C: h, the history part of each location (z units)
  std::vector<int> bins_;         // rows x C
};

class FrameModel {
 public:
  // Takes the tensors named as in expected_tensors(config) (already checked by the model
  // file reader; checked again here). weights: kFp32 (the reference) or kBf16.
  // contact_channels: the tokenizer's contact channels (0 or 2, channels 0 and 1), whose
  // distribution is over bins 0 and B-1 only.
  FrameModel(const FrameConfig& config, TensorMap tensors, const std::string& what,
             kernels::Precision weights = kernels::Precision::kFp32, int contact_channels = 0);

  const FrameConfig& config() const { return config_; }
  int contact_channels() const { return contact_channels_; }
  int64_t parameter_count() const { return dancelm::parameter_count(config_); }
  int64_t weight_bytes() const { return parameter_count() * 4; }
  kernels::Precision weight_precision() const { return weights_; }
  // Weight bytes one generated frame reads: one temporal step and C decoder steps (whose
  // weights stay in cache after the first).
  int64_t step_weight_bytes() const;
  void set_threads(int threads) { threads_ = threads; }
  int threads() const { return threads_; }

  StackConfig temporal_config() const;
  StackConfig decoder_config() const;
  KVCache new_temporal_cache(int batch) const { return KVCache(temporal_config(), batch); }

  // Appends n prefix tokens (tokens[s * n + i]) or n frames (bins[(s * n + i) * C + c]) to
  // every sequence of the temporal cache. ctx_out: the final-LayerNorm output of every new
  // position (batch x n x n_embd), or of the last one only (batch x n_embd) with last_only;
  // null for none.
  void temporal_tokens(KVCache& cache, const int* tokens, int n, float* ctx_out, bool last_only,
                       const TemporalExtras& extras = {}) const;
  void temporal_frames(KVCache& cache, const int* bins, int n, float* ctx_out, bool last_only,
                       const TemporalExtras& extras = {}) const;
  // The sum of the conditioning tokens' cond_in rows of each of `batch` prefixes (batch x
  // prefix tokens, BOS first) into out (batch x n_embd); zeros without frame_conditions.
  void condition_embedding(const int* prefixes, int batch, float* out) const;

 private:
  friend class DecodeRows;
  void temporal(KVCache& cache, const int* tokens, const int* bins, int n, float* ctx_out,
                bool last_only, const TemporalExtras& extras) const;

  FrameConfig config_;
  int contact_channels_ = 0;
  kernels::Precision weights_;
  int threads_ = 0;
  // Temporal input.
  std::vector<float> wte_, bin_emb_, frame_in_b_, wpe_;
  kernels::PackedMatrix frame_in_, value_in_;
  BlockStack temporal_;
  // Decoder input.
  kernels::PackedMatrix ctx_in_;
  std::vector<float> ctx_in_b_, query_, dec_wpe_, loc_in_, prev_bin_, prev_chan_, prev_value_,
      dec_start_;
  BlockStack decoder_;
  // Heads and the location path.
  kernels::PackedMatrix head_mix_, head_logits_;
  std::vector<float> head_mix_b_, head_logits_b_;
  std::vector<float> loc_hist_, loc_intra_, loc_bias_, log_scale_;
  MixtureHead mixture_;
  // Format version 3 options.
  std::vector<float> cond_in_;                        // condition tokens x D
  std::vector<float> beat_in_;                        // D x kBeatFeatures
  std::vector<float> head_contact_, head_contact_b_;  // 2 x d, 2
};

}  // namespace dancelm
