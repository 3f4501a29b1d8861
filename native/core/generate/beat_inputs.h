// The beats a generation request asks to follow, and the beat features of every frame
// (docs/FORMAT.md 5.1 and 5.2): a tempo and the frame of a first beat, or explicit beat
// times; frame 0 is the prompt's first frame (the first generated frame without a prompt),
// at the tokenizer's fps.
#pragma once
#include <array>
#include <string>
#include <vector>

#include "model/frame_config.h"

namespace dancelm {

struct BeatRequest {
  double bpm = 0.0;         // 0: no beat (unless beat_frames are given)
  double first_beat = 0.0;  // the frame of a beat, fractions allowed
  // Explicit beat times in frames (at least two, increasing); when given, they decide
  // the phase and the local tempo of every frame, and bpm / first_beat must be left at 0.
  std::vector<double> beat_frames;
  // Or a per-frame beat array, as a corpus stores it (docs/FORMAT.md 3.1): the tempo (0: no
  // beat) and the phase in [0, 1) of every frame of the timeline, both of one length.
  std::vector<double> frame_bpm, frame_phase;

  bool any() const { return bpm > 0.0 || !beat_frames.empty() || !frame_bpm.empty(); }
  // Throws dancelm::Error naming the field (bpm, first_beat, beat_frames, frame_bpm,
  // frame_phase); `frames`: the timeline's length a per-frame array must cover.
  void validate(int frames = 0) const;
};

using BeatFeatures = std::array<float, kBeatFeatures>;

// The features of frame `frame` (has beat, sin 2 pi phase, cos 2 pi phase, normalised tempo);
// all zero when the request has no beat.
BeatFeatures beat_features(const BeatRequest& beats, double fps, int frame);
// The features of frames [first, first + count), count x kBeatFeatures floats.
std::vector<float> beat_features(const BeatRequest& beats, double fps, int first, int count);

}  // namespace dancelm
