// Scoring with the frame-level model: the temporal transformer over a window of frames in
// one batched pass, then the channel decoder over many frames at once (each frame is a row
// of the decoder's batch). Windows follow the same rule as generation (context_window.h,
// one position per frame), so a score measures the contexts sampling uses. Separators are
// implied and cost nothing.
#include <algorithm>
#include <cmath>

#include "base/error.h"
#include "generate/beat_inputs.h"
#include "generate/cancelled.h"
#include "generate/context_window.h"
#include "generate/score.h"

namespace dancelm {

namespace {

constexpr int kRowsPerPass = 32;  // frames decoded together

}  // namespace

std::vector<double> score_tokens_frame(const Model& model, const std::vector<int>& seq,
                                       const std::vector<int>& order,
                                       const std::atomic<bool>* cancel, int keep_frames,
                                       int threads, int* window_slides, const BeatRequest& beats) {
  const Tokenizer& tok = model.tokenizer();
  const FrameModel& net = model.frame_model();
  const FrameConfig& fc = net.config();
  const int P = tok.prefix_length(), tpf = tok.tokens_per_frame(), C = tok.channels();
  const int D = fc.n_embd, A = fc.linear_frames;
  const int frames = (static_cast<int>(seq.size()) - P) / tpf;
  std::vector<int> bins(static_cast<size_t>(frames) * C);
  for (int f = 0; f < frames; ++f)
    std::copy(seq.begin() + P + static_cast<long>(f) * tpf,
              seq.begin() + P + static_cast<long>(f) * tpf + C,
              bins.begin() + static_cast<long>(f) * C);

  const std::vector<WindowSpan> spans =
      window_spans(ContextWindow(fc.temporal_positions(), P, 1, keep_frames), frames);
  KVCache cache = net.new_temporal_cache(1);
  cache.set_threads(threads);
  std::vector<double> bits(static_cast<size_t>(frames) * tpf, 0.0);
  std::vector<float> ctx;
  std::vector<double> log_p;
  std::vector<int> history;
  std::vector<bool> has;
  // The conditions on every frame (frame_conditions) and the beat features of the frame each
  // temporal position predicts (beat_inputs): the prefix's last position predicts the
  // window's first frame.
  std::vector<float> cond(D);
  net.condition_embedding(seq.data(), 1, cond.data());
  std::vector<float> prefix_beats, frame_beats;
  const bool with_beats = fc.beat_inputs && beats.any();
  // Windows as the sliding rule: frames first..kend, of which k..kend are scored here.
  for (const WindowSpan& span : spans) {
    if (cancel && cancel->load()) throw Cancelled();
    const int first = span.first_frame, k = span.first_predicted, kend = span.last_frame;
    const int n = kend - first;  // frames fed before the last one predicted
    ctx.assign(static_cast<size_t>(n + 1) * D, 0.0f);
    cache.clear();
    TemporalExtras extras;
    extras.cond = cond.data();
    if (with_beats) {
      prefix_beats.assign(static_cast<size_t>(P) * kBeatFeatures, 0.0f);
      const BeatFeatures f = beat_features(beats, tok.spec().fps, first);
      std::copy(f.begin(), f.end(), prefix_beats.end() - kBeatFeatures);
      frame_beats = beat_features(beats, tok.spec().fps, first + 1, n);
    }
    extras.beats = with_beats ? prefix_beats.data() : nullptr;
    net.temporal_tokens(cache, seq.data(), P, ctx.data(), true, extras);
    extras.beats = with_beats ? frame_beats.data() : nullptr;
    if (n > 0)
      net.temporal_frames(cache, bins.data() + static_cast<size_t>(first) * C, n, ctx.data() + D,
                          false, extras);
    // ctx row i predicts frame first + i.
    for (int a = k; a <= kend; a += kRowsPerPass) {
      if (cancel && cancel->load()) throw Cancelled();
      const int rows = std::min(kRowsPerPass, kend + 1 - a);
      DecodeRows dec(net, rows, order);
      dec.set_threads(threads);
      history.assign(static_cast<size_t>(rows) * std::max(A, 1) * C, 0);
      has.assign(rows, false);
      for (int r = 0; r < rows; ++r) {
        const int f = a + r;
        has[r] = f > first;
        for (int h = 0; h < A && has[r]; ++h) {
          const int src = std::max(first, f - 1 - h);
          std::copy(bins.begin() + static_cast<long>(src) * C,
                    bins.begin() + static_cast<long>(src + 1) * C,
                    history.begin() + (static_cast<size_t>(r) * A + h) * C);
        }
      }
      dec.begin(ctx.data() + static_cast<size_t>(a - first) * D, history.data(), &has);
      for (int r = 0; r < rows; ++r)
        for (int c = 0; c < C; ++c) dec.set_bin(r, c, bins[static_cast<size_t>(a + r) * C + c]);
      log_p.assign(static_cast<size_t>(rows) * C, 0.0);
      dec.score_all(log_p.data());
      for (int r = 0; r < rows; ++r)
        for (int c = 0; c < C; ++c)
          bits[static_cast<size_t>(a + r) * tpf + c] =
              -log_p[static_cast<size_t>(r) * C + c] / std::log(2.0);
    }
  }
  *window_slides = std::max(0, static_cast<int>(spans.size()) - 1);
  return bits;
}

}  // namespace dancelm
