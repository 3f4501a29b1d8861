#include "audio/onset_envelope.h"

#include <algorithm>
#include <cmath>
#include <complex>

#include "audio/fft.h"
#include "base/error.h"

namespace dancelm {

namespace {

constexpr double kWindowSeconds = 0.03;  // the window: the largest power of two within this
constexpr double kValuesPerSecond = 100.0;
constexpr double kTopHz = 11000.0;  // bins above carry hiss more than onsets
constexpr double kLowHz = 30.0;
constexpr int kBands = 48;
constexpr double kCompression = 1000.0;  // log(1 + C |X|): about 60 dB of range
constexpr double kDetrendSeconds = 1.0;  // the running mean removed (noise floor, swells)

int window_size(double rate) {
  int n = 16;
  while (2.0 * n <= kWindowSeconds * rate) n *= 2;
  return n;
}

// Band edges (FFT bin indices, increasing, from 1): kBands bands spaced evenly in log
// frequency from kLowHz to the top, each at least one bin wide. Averaging the bins of a band
// before the log keeps noise from adding a flux of its own in every bin.
std::vector<int> band_edges(int n, double rate) {
  const int top = std::max(2, std::min(n / 2, static_cast<int>(kTopHz * n / rate)));
  std::vector<int> edges{std::max(1, static_cast<int>(kLowHz * n / rate))};
  for (int b = 1; b <= kBands; ++b) {
    const double hz = kLowHz * std::pow(kTopHz / kLowHz, double(b) / kBands);
    const int edge = std::min(top, static_cast<int>(std::lround(hz * n / rate)));
    if (edge > edges.back()) edges.push_back(edge);
  }
  if (edges.size() < 2) edges.push_back(edges.back() + 1);
  return edges;
}

// Log-compressed band magnitudes of two real frames packed into one complex transform `z`
// (x + i y), separated here: X[k] = (Z[k] + conj Z[N-k]) / 2, Y[k] = (Z[k] - conj Z[N-k]) / 2i.
void band_log_magnitudes(const std::vector<std::complex<float>>& z, const std::vector<int>& edges,
                         float scale, float* first, float* second) {
  const int n = static_cast<int>(z.size());
  for (size_t b = 0; b + 1 < edges.size(); ++b) {
    float power_x = 0.0f, power_y = 0.0f;
    for (int k = edges[b]; k < edges[b + 1]; ++k) {
      const std::complex<float> a = z[k], c = std::conj(z[(n - k) % n]);
      const float xr = a.real() + c.real(), xi = a.imag() + c.imag();
      const float yr = a.imag() - c.imag(), yi = c.real() - a.real();
      power_x += xr * xr + xi * xi;
      power_y += yr * yr + yi * yi;
    }
    const float width = static_cast<float>(edges[b + 1] - edges[b]);
    first[b] = std::log1p(scale * 0.5f * std::sqrt(power_x / width));
    second[b] = std::log1p(scale * 0.5f * std::sqrt(power_y / width));
  }
}

}  // namespace

OnsetEnvelope onset_envelope(const std::vector<float>& samples, double rate) {
  if (!(rate >= 1000.0) || !std::isfinite(rate))
    throw Error("audio: sample rate " + std::to_string(rate) +
                " Hz is too low for beat tracking (1000 Hz or more)");
  OnsetEnvelope env;
  env.window = window_size(rate);
  env.hop = std::max(1, static_cast<int>(std::lround(rate / kValuesPerSecond)));
  env.fps = rate / env.hop;
  const int n = env.window, half = n / 2;
  const long total = static_cast<long>(samples.size());
  if (total < n) return env;
  // Frame i is centred on sample i * hop (the signal padded with zeros at both ends).
  const long frames = total / env.hop + 1;
  const std::vector<int> edges = band_edges(n, rate);
  const int bins = static_cast<int>(edges.size()) - 1;
  std::vector<float> hann(n);
  for (int i = 0; i < n; ++i) hann[i] = static_cast<float>(0.5 - 0.5 * std::cos(2 * M_PI * i / n));
  const float scale = static_cast<float>(kCompression / (0.5 * n));  // a Hann window's gain
  const Fft fft(n);
  std::vector<std::complex<float>> z(n);
  std::vector<float> previous(bins), first(bins), second(bins);
  env.values.assign(frames, 0.0f);
  auto frame_sample = [&](long frame, int i) {
    const long at = frame * env.hop - half + i;
    return at >= 0 && at < total ? samples[at] * hann[i] : 0.0f;
  };
  auto flux = [&](const std::vector<float>& now) {
    float sum = 0.0f;
    for (int k = 0; k < bins; ++k) sum += std::max(0.0f, now[k] - previous[k]);
    return sum;
  };
  for (long f = 0; f < frames; f += 2) {
    const bool pair = f + 1 < frames;
    for (int i = 0; i < n; ++i) z[i] = {frame_sample(f, i), pair ? frame_sample(f + 1, i) : 0.0f};
    fft.forward(z.data());
    band_log_magnitudes(z, edges, scale, first.data(), second.data());
    env.values[f] = f == 0 ? 0.0f : flux(first);
    previous = first;
    if (pair) {
      env.values[f + 1] = flux(second);
      previous = second;
    }
  }

  // Detrend with a running mean (a prefix sum), keep the rises, scale to unit deviation.
  const long reach = std::max(1L, static_cast<long>(0.5 * kDetrendSeconds * env.fps));
  std::vector<double> prefix(frames + 1, 0.0);
  for (long i = 0; i < frames; ++i) prefix[i + 1] = prefix[i] + env.values[i];
  std::vector<float> out(frames);
  for (long i = 0; i < frames; ++i) {
    const long lo = std::max(0L, i - reach), hi = std::min(frames, i + reach + 1);
    const double mean = (prefix[hi] - prefix[lo]) / (hi - lo);
    out[i] = static_cast<float>(std::max(0.0, env.values[i] - mean));
  }
  double sum2 = 0.0;
  for (float v : out) sum2 += double(v) * v;
  const double deviation = std::sqrt(sum2 / frames);
  if (deviation > 1e-9)
    for (float& v : out) v = static_cast<float>(v / deviation);
  env.values = std::move(out);
  return env;
}

}  // namespace dancelm
