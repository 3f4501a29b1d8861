// Scoring: how many bits the model needs for a clip (the paper's bits/frame), in total, per
// joint and per token. Every token after the conditioning prefix is scored with the model's
// full softmax (no grammar renormalisation): the frame's channel tokens and its separator.
// Long clips use the same sliding window as generation (context_window.h).
#pragma once
#include <atomic>
#include <string>
#include <utility>
#include <vector>

#include "generate/beat_inputs.h"
#include "model/model.h"
#include "motion/clip.h"

namespace dancelm {

struct ScoreReport {
  int frames = 0;
  int tokens = 0;  // scored tokens: frames * tokens_per_frame
  double total_bits = 0.0;
  double bits_per_frame = 0.0;  // total_bits / frames
  double bits_per_token = 0.0;  // total_bits / tokens
  // bits per frame of each joint's channels ("root" for the root channels, "contact" for the
  // contact channels), channel order.
  std::vector<std::pair<std::string, double>> per_joint;
  // With contact channels: bits_per_frame without them (they are reported on their own).
  bool has_contact = false;
  double bits_per_frame_without_contact = 0.0;
  double separator_bits_per_frame = 0.0;
  std::vector<double> token_bits;  // one per scored token, in sequence order
  int window_slides = 0;
  std::string to_json(bool with_tokens = false) const;
};

// first_joints (frame-level models only): joints ("root" or kept SMPL joints) whose channels
// come first in every frame's order, as when they are controlled in generation; the other
// channels are then predicted knowing them. Empty: the canonical order (the flat model's).
// beats (models with beat inputs only): the clip's beats, frame 0 its first frame at the
// tokenizer's fps.
ScoreReport score(const Model& model, const Clip& clip, const Conditions& conditions,
                  const std::atomic<bool>* cancel = nullptr, int keep_frames = 0, int threads = 0,
                  const std::vector<std::string>& first_joints = {}, const BeatRequest& beats = {});

// Bits of every scored token of `seq` (prefix, then frames and separators), in sequence
// order; one function per architecture (score.cpp, score_frame.cpp).
std::vector<double> score_tokens_gpt(const Model& model, const std::vector<int>& seq,
                                     const std::atomic<bool>* cancel, int keep_frames, int threads,
                                     int* window_slides);
std::vector<double> score_tokens_frame(const Model& model, const std::vector<int>& seq,
                                       const std::vector<int>& order,
                                       const std::atomic<bool>* cancel, int keep_frames,
                                       int threads, int* window_slides,
                                       const BeatRequest& beats = {});

}  // namespace dancelm
