#include "audio/beat_grid.h"

#include <cmath>
#include <cstdio>

#include "base/error.h"

namespace dancelm {

namespace {

std::string number(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.4g", v);
  return text;
}

}  // namespace

std::vector<BeatFrame> beat_grid(const std::vector<double>& beats, double fps, int frames,
                                 double start_time) {
  if (!(fps > 0) || !std::isfinite(fps)) throw Error("beat grid: fps " + number(fps) + " <= 0");
  if (frames < 0) throw Error("beat grid: " + std::to_string(frames) + " frames");
  if (!std::isfinite(start_time)) throw Error("beat grid: start time is not finite");
  for (size_t k = 0; k < beats.size(); ++k) {
    if (!std::isfinite(beats[k]))
      throw Error("beat grid: beat " + std::to_string(k + 1) + " is not a finite time");
    if (k > 0 && !(beats[k] > beats[k - 1]))
      throw Error("beat grid: beat " + std::to_string(k + 1) + " at " + number(beats[k]) +
                  " s does not come after beat " + std::to_string(k) + " at " +
                  number(beats[k - 1]) + " s");
  }
  std::vector<BeatFrame> out(frames);
  if (beats.size() < 2) return out;
  const double first_gap = beats[1] - beats[0];
  const double last_gap = beats.back() - beats[beats.size() - 2];
  size_t k = 0;  // beats[k] <= t < beats[k + 1] for the frame at t (frames go forward)
  for (int f = 0; f < frames; ++f) {
    const double t = start_time + f / fps;
    double from, gap;
    if (t < beats.front()) {
      gap = first_gap;
      from = beats.front() - std::ceil((beats.front() - t) / gap) * gap;
    } else if (t >= beats.back()) {
      gap = last_gap;
      from = beats.back() + std::floor((t - beats.back()) / gap) * gap;
    } else {
      while (k + 2 < beats.size() && beats[k + 1] <= t) ++k;
      from = beats[k];
      gap = beats[k + 1] - beats[k];
    }
    double phase = (t - from) / gap;
    if (phase >= 1.0 || phase < 0.0) phase -= std::floor(phase);  // rounding at a beat
    if (phase >= 1.0) phase = 0.0;
    out[f] = {true, phase, 60.0 / gap};
  }
  return out;
}

std::vector<double> steady_beats(double bpm, double first_beat, double from, double to) {
  if (!(bpm > 0 && bpm <= 1000)) throw Error("bpm " + number(bpm) + " is outside (0, 1000]");
  if (!std::isfinite(first_beat) || !std::isfinite(from) || !std::isfinite(to))
    throw Error("steady beats: a time is not finite");
  if (to < from) throw Error("steady beats: the range ends before it starts");
  const double gap = 60.0 / bpm;
  const double k0 = std::floor((from - first_beat) / gap) - 1;
  const double k1 = std::ceil((to - first_beat) / gap) + 1;
  if (k1 - k0 > 10000000) throw Error("steady beats: more than 10 million beats");
  std::vector<double> out;
  for (double k = k0; k <= k1; ++k) out.push_back(first_beat + k * gap);
  return out;
}

TempoFold fold_tempo(double bpm, double lo, double hi) {
  TempoFold fold;
  fold.bpm = bpm;
  if (!(bpm > 0) || !std::isfinite(bpm)) return fold;
  if (!(lo > 0 && hi >= lo)) throw Error("fold_tempo: range " + number(lo) + "-" + number(hi));
  double factor = 1.0;
  while (bpm * factor > hi && factor > 1e-6) factor /= 2;
  while (bpm * factor < lo && factor < 1e6) factor *= 2;
  if (bpm * factor > hi) {
    // Between hi and 2 lo: nothing lands inside; the nearer side in octaves.
    const double above = std::log2(bpm * factor / hi), below = std::log2(lo / (bpm * factor / 2));
    if (below < above) factor /= 2;
  }
  fold.factor = factor;
  fold.bpm = bpm * factor;
  const std::string range = number(lo) + "-" + number(hi) + " BPM";
  const bool inside = fold.bpm >= lo && fold.bpm <= hi;
  if (factor != 1.0) {
    const std::string how = factor == 0.5   ? "halved"
                            : factor == 2.0 ? "doubled"
                                            : "scaled by " + number(factor);
    fold.message = number(bpm) + " BPM is outside the " + range + " the model learned: " + how +
                   " to " + number(fold.bpm) + " BPM" + (inside ? "" : " (still outside)");
  } else if (!inside) {
    fold.message = number(bpm) + " BPM is outside the " + range +
                   " the model learned, and halving or doubling does not bring it inside";
  }
  return fold;
}

std::vector<double> fold_beats(const std::vector<double>& beats, double factor) {
  if (!(factor > 0) || !std::isfinite(factor)) throw Error("fold_beats: factor " + number(factor));
  std::vector<double> out = beats;
  for (double f = factor; f < 0.75; f *= 2) {
    std::vector<double> every_other;
    for (size_t k = 0; k < out.size(); k += 2) every_other.push_back(out[k]);
    out = every_other;
  }
  for (double f = factor; f > 1.5; f /= 2) {
    std::vector<double> doubled;
    for (size_t k = 0; k < out.size(); ++k) {
      doubled.push_back(out[k]);
      if (k + 1 < out.size()) doubled.push_back(0.5 * (out[k] + out[k + 1]));
    }
    out = doubled;
  }
  return out;
}

double beats_bpm(const std::vector<double>& beats) {
  if (beats.size() < 2) return 0.0;
  const double count = static_cast<double>(beats.size());
  const double mean_k = 0.5 * (count - 1);
  double mean_t = 0.0;
  for (double t : beats) mean_t += t;
  mean_t /= count;
  double num = 0.0, den = 0.0;
  for (size_t k = 0; k < beats.size(); ++k) {
    num += (k - mean_k) * (beats[k] - mean_t);
    den += (k - mean_k) * (k - mean_k);
  }
  return num > 0 ? 60.0 * den / num : 0.0;
}

ModelBeats beats_for_model(const std::vector<double>& beats) {
  ModelBeats out;
  out.detected_bpm = beats_bpm(beats);
  out.fold = fold_tempo(out.detected_bpm);
  out.beats = fold_beats(beats, out.fold.factor);
  return out;
}

}  // namespace dancelm
