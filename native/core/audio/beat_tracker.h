// A beat tracker without learned weights (docs/MUSIC.md): the onset envelope
// (onset_envelope.h); the tempo from its autocorrelation, weighted by a log-normal prior
// over tempi and summed over the lag's multiples (a comb), refined to a fraction of a lag;
// the beats by dynamic programming over the envelope (Ellis 2007: each beat's score is the
// onset strength there plus the best earlier beat's, less a penalty on the log of how far
// their gap is from the tempo's period), which lets the beats follow a drifting tempo; each
// beat then moved to the envelope's peak within a fraction of a frame.
#pragma once
#include <vector>

#include "audio/onset_envelope.h"

namespace dancelm {

struct BeatTrackerOptions {
  double prior_bpm = 110.0;    // the centre of the tempo prior
  double prior_octaves = 0.7;  // its width (standard deviation in octaves)
  double min_bpm = 40.0;       // the tempi considered
  double max_bpm = 240.0;
  double tightness = 100.0;  // how strongly beat gaps keep to the period (Ellis's alpha)
};

struct BeatTrack {
  double bpm = 0.0;           // 60 over the beats' mean gap (a least-squares line); 0: none
  std::vector<double> beats;  // beat times in seconds, increasing
  double first_beat() const { return beats.empty() ? 0.0 : beats.front(); }
  double envelope_fps = 0.0;  // of the onset envelope the beats were found in
};

// The beats of a mono signal at `rate` samples per second. Silence, or a signal without a
// steady pulse, gives bpm 0 and no beats.
BeatTrack track_beats(const std::vector<float>& samples, double rate,
                      const BeatTrackerOptions& options = {});
// The same from an onset envelope already computed.
BeatTrack track_beats(const OnsetEnvelope& envelope, const BeatTrackerOptions& options = {});
// The tempo (BPM) the autocorrelation of the envelope finds, before the beats are placed.
double estimate_tempo(const OnsetEnvelope& envelope, const BeatTrackerOptions& options = {});

}  // namespace dancelm
