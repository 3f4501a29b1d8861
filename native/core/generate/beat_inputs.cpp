// Beat features of frames (docs/FORMAT.md 5.2): phase from a tempo grid or from explicit beat
// times, and the tempo normalised as the model's training did (frame_model.py beat_features).
#include "generate/beat_inputs.h"

#include <cmath>

#include "base/error.h"

namespace dancelm {

namespace {
constexpr double kTwoPi = 6.28318530717958647692;
constexpr double kTempoCentre = 107.5, kTempoHalfRange = 27.5;  // 80..135 BPM -> -1..1
constexpr double kMaxBpm = 1000.0;

BeatFeatures features(double bpm, double phase) {
  const double angle = kTwoPi * phase;
  return {1.0f, static_cast<float>(std::sin(angle)), static_cast<float>(std::cos(angle)),
          static_cast<float>((bpm - kTempoCentre) / kTempoHalfRange)};
}
}  // namespace

void BeatRequest::validate(int frames) const {
  if (!std::isfinite(bpm) || bpm < 0.0 || bpm > kMaxBpm)
    throw Error("bpm must be from 0 (no beat) to 1000, got " + std::to_string(bpm));
  if (!std::isfinite(first_beat))
    throw Error("first_beat must be a finite frame number, got " + std::to_string(first_beat));
  if (!frame_bpm.empty() || !frame_phase.empty()) {
    if (bpm != 0.0 || first_beat != 0.0 || !beat_frames.empty())
      throw Error("frame_bpm and frame_phase replace bpm, first_beat and beat_frames");
    if (frame_bpm.size() != frame_phase.size())
      throw Error("frame_bpm has " + std::to_string(frame_bpm.size()) + " frames, frame_phase " +
                  std::to_string(frame_phase.size()));
    if (static_cast<int>(frame_bpm.size()) < frames)
      throw Error("frame_bpm and frame_phase cover " + std::to_string(frame_bpm.size()) +
                  " frames, the timeline has " + std::to_string(frames));
    for (size_t f = 0; f < frame_bpm.size(); ++f) {
      if (!std::isfinite(frame_bpm[f]) || frame_bpm[f] < 0.0 || frame_bpm[f] > kMaxBpm)
        throw Error("frame_bpm[" + std::to_string(f) + "] must be from 0 (no beat) to 1000");
      if (!(frame_phase[f] >= 0.0 && frame_phase[f] < 1.0))
        throw Error("frame_phase[" + std::to_string(f) + "] must be in [0, 1)");
    }
    return;
  }
  if (beat_frames.empty()) return;
  if (bpm != 0.0 || first_beat != 0.0)
    throw Error("beat_frames replace bpm and first_beat: give one or the other");
  if (beat_frames.size() < 2)
    throw Error("beat_frames needs at least two beats, got " + std::to_string(beat_frames.size()));
  for (size_t i = 0; i < beat_frames.size(); ++i) {
    if (!std::isfinite(beat_frames[i]))
      throw Error("beat_frames[" + std::to_string(i) + "] is not a finite frame number");
    if (i > 0 && !(beat_frames[i] > beat_frames[i - 1]))
      throw Error("beat_frames must increase: beat " + std::to_string(i) + " (" +
                  std::to_string(beat_frames[i]) + ") is not after beat " + std::to_string(i - 1) +
                  " (" + std::to_string(beat_frames[i - 1]) + ")");
  }
}

BeatFeatures beat_features(const BeatRequest& beats, double fps, int frame) {
  if (!beats.frame_bpm.empty()) {
    const size_t f = static_cast<size_t>(frame);
    if (frame < 0 || f >= beats.frame_bpm.size() || beats.frame_bpm[f] <= 0.0)
      return {0.0f, 0.0f, 0.0f, 0.0f};
    return features(beats.frame_bpm[f], beats.frame_phase[f]);
  }
  if (!beats.beat_frames.empty()) {
    const std::vector<double>& b = beats.beat_frames;
    // The interval holding the frame; before the first and after the last beat, the
    // nearest interval extended.
    size_t i = 0;
    while (i + 2 < b.size() && frame >= b[i + 1]) ++i;
    const double length = b[i + 1] - b[i];
    const double t = (frame - b[i]) / length;
    return features(60.0 * fps / length, t - std::floor(t));
  }
  if (beats.bpm <= 0.0) return {0.0f, 0.0f, 0.0f, 0.0f};
  const double beats_done = (frame - beats.first_beat) * beats.bpm / (60.0 * fps);
  return features(beats.bpm, beats_done - std::floor(beats_done));
}

std::vector<float> beat_features(const BeatRequest& beats, double fps, int first, int count) {
  std::vector<float> out;
  out.reserve(static_cast<size_t>(count) * kBeatFeatures);
  for (int f = first; f < first + count; ++f) {
    const BeatFeatures x = beat_features(beats, fps, f);
    out.insert(out.end(), x.begin(), x.end());
  }
  return out;
}

}  // namespace dancelm
