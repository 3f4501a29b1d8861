#include "audio/beat_tracker.h"

#include <algorithm>
#include <cmath>

#include "audio/beat_grid.h"
#include "base/error.h"

namespace dancelm {

namespace {

constexpr int kCombMultiples = 4;  // the comb: lags L, 2L, 3L, 4L

double root_mean_square(const std::vector<float>& v) {
  double s = 0.0;
  for (float x : v) s += double(x) * x;
  return v.empty() ? 0.0 : std::sqrt(s / v.size());
}

// Autocorrelation r[L] of v for L < count, each lag's sum over its own overlap.
std::vector<double> autocorrelation(const std::vector<float>& v, int count) {
  const int n = static_cast<int>(v.size());
  std::vector<double> r(count, 0.0);
  for (int lag = 0; lag < count && lag < n; ++lag) {
    double s = 0.0;
    for (int i = 0; i + lag < n; ++i) s += double(v[i]) * v[i + lag];
    r[lag] = s / (n - lag);
  }
  return r;
}

// The peak of y near `at` (within +-reach), refined by a parabola through its neighbours.
double refined_peak(const std::vector<double>& y, int at, int reach) {
  const int n = static_cast<int>(y.size());
  int best = -1;
  for (int i = std::max(1, at - reach); i <= std::min(n - 2, at + reach); ++i)
    if (best < 0 || y[i] > y[best]) best = i;
  if (best < 0) return at;
  const double a = y[best - 1], b = y[best], c = y[best + 1];
  const double curvature = a - 2 * b + c;
  const double offset = curvature < 0 ? std::clamp(0.5 * (a - c) / curvature, -0.5, 0.5) : 0.0;
  return best + offset;
}

void check_options(const BeatTrackerOptions& o) {
  if (!(o.min_bpm > 0 && o.max_bpm > o.min_bpm && std::isfinite(o.max_bpm)))
    throw Error("beat tracker: min_bpm " + std::to_string(o.min_bpm) + " and max_bpm " +
                std::to_string(o.max_bpm) + " must satisfy 0 < min_bpm < max_bpm");
  if (!(o.prior_bpm > 0 && o.prior_octaves > 0 && o.tightness >= 0 &&
        std::isfinite(o.prior_bpm + o.prior_octaves + o.tightness)))
    throw Error("beat tracker: prior_bpm and prior_octaves must be positive, tightness >= 0");
}

}  // namespace

double estimate_tempo(const OnsetEnvelope& env, const BeatTrackerOptions& o) {
  check_options(o);
  const int n = static_cast<int>(env.values.size());
  const double fps = env.fps;
  const int shortest = std::max(1, static_cast<int>(std::floor(60.0 * fps / o.max_bpm)));
  const int longest = static_cast<int>(std::ceil(60.0 * fps / o.min_bpm));
  if (n < 2 * shortest + 2 || root_mean_square(env.values) <= 0) return 0.0;
  const std::vector<double> r = autocorrelation(env.values, kCombMultiples * longest + 2);
  int best = -1;
  double best_score = 0.0;
  for (int lag = shortest; lag <= longest && lag < n / 2; ++lag) {
    // The comb: the peak near each multiple, within half a lag's rounding times m (a lag
    // is a whole number of frames, the period is not).
    double comb = 0.0;
    for (int m = 1; m <= kCombMultiples; ++m) {
      const int reach = m / 2;
      double peak = 0.0;
      for (int j = m * lag - reach; j <= m * lag + reach; ++j)
        if (j > 0 && j < static_cast<int>(r.size())) peak = std::max(peak, r[j]);
      comb += peak;
    }
    const double octaves = std::log2(60.0 * fps / lag / o.prior_bpm) / o.prior_octaves;
    const double score = comb * std::exp(-0.5 * octaves * octaves);
    if (score > best_score) {
      best_score = score;
      best = lag;
    }
  }
  if (best < 0) return 0.0;
  // The period to a fraction of a lag: the peaks near its multiples, refined, fitted by a
  // line through the origin (a multiple m pins the period m times more closely).
  double num = 0.0, den = 0.0;
  for (int m = 1;
       m <= kCombMultiples && m * best + 1 < static_cast<int>(r.size()) && m * best < n / 2; ++m) {
    const double peak = refined_peak(r, m * best, m);
    num += m * peak;
    den += double(m) * m;
  }
  const double period = den > 0 ? num / den : best;
  return 60.0 * fps / period;
}

BeatTrack track_beats(const OnsetEnvelope& env, const BeatTrackerOptions& o) {
  BeatTrack track;
  track.envelope_fps = env.fps;
  const double tempo = estimate_tempo(env, o);
  if (tempo <= 0) return track;
  const int n = static_cast<int>(env.values.size());
  const double period = 60.0 * env.fps / tempo;

  // Local score: the envelope smoothed by a Gaussian a 32nd of the period wide.
  const double sigma = std::max(0.5, period / 32.0);
  const int reach = static_cast<int>(std::ceil(3 * sigma));
  std::vector<double> kernel(2 * reach + 1);
  for (int k = -reach; k <= reach; ++k)
    kernel[k + reach] = std::exp(-0.5 * k * k / (sigma * sigma));
  std::vector<double> local(n, 0.0);
  for (int i = 0; i < n; ++i) {
    double s = 0.0;
    for (int k = -reach; k <= reach; ++k)
      if (i + k >= 0 && i + k < n) s += kernel[k + reach] * env.values[i + k];
    local[i] = s;
  }

  // Dynamic programming: the best chain of beats ending at each frame.
  const int nearest = std::max(1, static_cast<int>(std::lround(period / 2)));
  const int farthest = std::max(nearest, static_cast<int>(std::lround(2 * period)));
  std::vector<double> penalty(farthest + 1, 0.0);
  for (int gap = nearest; gap <= farthest; ++gap) {
    const double l = std::log(gap / period);
    penalty[gap] = o.tightness * l * l;
  }
  std::vector<double> cumulative(n);
  std::vector<int> previous(n, -1);
  for (int i = 0; i < n; ++i) {
    double best = 0.0;
    int from = -1;
    for (int gap = nearest; gap <= farthest && gap <= i; ++gap) {
      const double s = cumulative[i - gap] - penalty[gap];
      if (from < 0 || s > best) {
        best = s;
        from = i - gap;
      }
    }
    // A chain starts afresh where its best predecessor would only lower the score.
    if (from >= 0 && best > 0) {
      cumulative[i] = local[i] + best;
      previous[i] = from;
    } else {
      cumulative[i] = local[i];
    }
  }

  // The last beat: the best chain end within the last period (Ellis 2007); the last local
  // maximum instead (librosa's rule) may be an off-beat that a strong chain ends in.
  // Beats the chain runs on into silence are trimmed below.
  const int last_span = std::max(1, static_cast<int>(std::ceil(period)));
  int last = n - 1;
  for (int i = n - 1; i >= std::max(0, n - last_span); --i)
    if (cumulative[i] > cumulative[last]) last = i;
  std::vector<int> frames;
  for (int i = last; i >= 0; i = previous[i]) frames.push_back(i);
  std::reverse(frames.begin(), frames.end());

  // Leading and trailing beats in silence (weaker than half the beats' typical strength).
  double sum2 = 0.0;
  for (int f : frames) sum2 += local[f] * local[f];
  const double weak = 0.5 * std::sqrt(sum2 / frames.size());
  size_t lo = 0, hi = frames.size();
  while (lo < hi && local[frames[lo]] < weak) ++lo;
  while (hi > lo && local[frames[hi - 1]] < weak) --hi;
  if (hi - lo < 2) return track;

  for (size_t k = lo; k < hi; ++k) {
    const int f = frames[k];
    double offset = 0.0;
    if (f > 0 && f + 1 < n) {
      const double a = local[f - 1], b = local[f], c = local[f + 1];
      const double curvature = a - 2 * b + c;
      if (curvature < 0 && b >= a && b >= c)
        offset = std::clamp(0.5 * (a - c) / curvature, -0.5, 0.5);
    }
    track.beats.push_back(env.start_time + (f + offset) / env.fps);
  }
  track.bpm = beats_bpm(track.beats);
  return track;
}

BeatTrack track_beats(const std::vector<float>& samples, double rate,
                      const BeatTrackerOptions& options) {
  return track_beats(onset_envelope(samples, rate), options);
}

}  // namespace dancelm
