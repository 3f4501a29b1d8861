// The onset-strength envelope of a signal: spectral flux (the half-wave rectified rise of
// the log-compressed magnitude spectrum, summed over bins up to 11 kHz) of a short-time
// Fourier transform with a Hann window of about 23 ms and a hop of about 10 ms, detrended
// and scaled to unit standard deviation. Peaks mark where notes and drum hits start.
#pragma once
#include <vector>

namespace dancelm {

struct OnsetEnvelope {
  double fps = 0.0;           // envelope values per second (the rate over the hop)
  double start_time = 0.0;    // the time, in seconds, of values[0]
  std::vector<float> values;  // one per hop; zero mean is not implied, >= 0
  int window = 0;             // the STFT's window, in samples
  int hop = 0;                // samples per value
};

// `rate`: samples per second, 1000 or more (dancelm::Error otherwise). A signal shorter than
// a window gives an empty envelope.
OnsetEnvelope onset_envelope(const std::vector<float>& samples, double rate);

}  // namespace dancelm
