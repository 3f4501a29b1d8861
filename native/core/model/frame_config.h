// The frame-level model's hyperparameters (scripts/dancelm_tools/frame_model.py FrameConfig), as
// stored in a model file's `model_config` metadata with "architecture": "frame", and the tensors
// they imply (docs/FORMAT.md, "Model file").
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "model/model_config.h"

namespace dancelm {

// Beat features of a frame (docs/FORMAT.md 5.1): has beat, sin and cos of the phase, the
// tempo as (bpm - 107.5) / 27.5; all zero for "no beat".
constexpr int kBeatFeatures = 4;
constexpr int kContactHeadChannels = 2;

struct FrameConfig {
  int vocab_size = 0;    // the tokenizer's vocabulary (prefix tokens are embedded by id)
  int channels = 0;      // the tokenizer's channels per frame
  int bins = 0;          // the tokenizer's bins
  int prefix = 0;        // BOS + conditioning tokens
  int block_frames = 0;  // frames the temporal window holds after the prefix
  int n_layer = 0, n_head = 0, n_embd = 0;        // temporal transformer
  int bin_embd = 0;                               // per-channel bin embedding in the input
  int dec_layer = 0, dec_head = 0, dec_embd = 0;  // channel decoder
  int mixtures = 0;                               // logistic components per channel (0: none)
  bool softmax = false;                           // free logits over the bins
  int linear_frames = 0;  // previous frames in the linear location path (0: none)
  // Format version 3 (docs/FORMAT.md 5.1; absent in older files: false).
  bool frame_conditions = false;  // the conditions' embedding added to every frame's input
  bool beat_inputs = false;       // the predicted frame's beat features as an input
  bool contact_head = false;      // a Bernoulli head for the two contact channels

  // Rows of temporal.cond_in: the conditioning tokens (after the bins, SEP and BOS).
  int condition_tokens() const { return vocab_size - bins - 2; }
  bool uses_version_3() const { return frame_conditions || beat_inputs || contact_head; }

  int temporal_positions() const { return prefix + block_frames; }
  std::string to_json() const;
  // Throws dancelm::Error naming `what` and the field for anything missing or invalid; the
  // fields of format version 3 are refused in files of an older `format_version`.
  static FrameConfig from_json(const std::string& json_text, const std::string& what,
                               int format_version = 3);
  void validate(const std::string& what) const;
};

// Every tensor a frame model of this config stores, with its shape (FrameLM.state_dict()).
std::vector<ExpectedTensor> expected_tensors(const FrameConfig& config);
int64_t parameter_count(const FrameConfig& config);

}  // namespace dancelm
