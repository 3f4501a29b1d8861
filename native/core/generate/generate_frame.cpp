// Sampling with the frame-level model: one temporal step per frame (the prompt in one
// batched pass), then the channel decoder over the frame's channels in order, controlled
// channels first so that every sampled channel sees the animator's keys of the same frame.
// Every variation of the batch runs each step together. With guidance (docs/FORMAT.md 5.2)
// the batch holds 2V rows: rows 0..V-1 conditioned (the request's conditions and beats),
// rows V..2V-1 unconditioned (every condition none, no beat); both read the same drawn bins,
// and each sampled channel mixes the two distributions before the sampling chain. With
// feet_on_floor every variation's frame then goes through the contact step (feet_on_floor.h),
// and its re-binned tokens are the history the next frame sees.
#include <algorithm>

#include "base/error.h"
#include "generate/beat_inputs.h"
#include "generate/context_window.h"
#include "generate/generate_internal.h"
#include "model/block_stack.h"

namespace dancelm {

namespace {

// Position -> channel: the controlled channels first (in channel order), then the rest.
std::vector<int> controlled_first(int channels, const std::vector<int>& controlled) {
  std::vector<int> order(controlled);
  for (int c = 0; c < channels; ++c)
    if (!std::binary_search(controlled.begin(), controlled.end(), c)) order.push_back(c);
  return order;
}

}  // namespace

SampledFrames sample_frames(const Model& model, const GenerateRequest& r, const SamplingPlan& plan,
                            const ProgressCallback& progress, const std::atomic<bool>* cancel) {
  const Tokenizer& tok = model.tokenizer();
  const FrameModel& net = model.frame_model();
  const FrameConfig& fc = net.config();
  const int P = tok.prefix_length(), C = tok.channels(), B = tok.bins(), V = r.variations;
  const int D = fc.n_embd, A = fc.linear_frames;
  const double fps = tok.spec().fps;
  const bool guided = plan.guided;
  const int R = guided ? 2 * V : V;  // rows of the batch
  const bool beats = fc.beat_inputs && r.beats.any();
  // One temporal position per frame: the flat rule with one token per frame.
  ContextWindow window(fc.temporal_positions(), P, 1, r.keep_frames);

  std::vector<std::vector<int>> frames(V, plan.prompt_bins);  // every frame so far, per variation
  std::vector<Rng> rngs;
  for (int v = 0; v < V; ++v) rngs.emplace_back(variation_seed(r.seed, v));
  KVCache cache = net.new_temporal_cache(R);
  cache.set_threads(r.threads);
  DecodeRows rows(net, R, controlled_first(C, plan.controlled));
  rows.set_threads(r.threads);
  const std::vector<int>& order = rows.order();

  // Each row's prefix and the conditions it adds to every frame.
  std::vector<int> prefixes;
  for (int row = 0; row < R; ++row) {
    const std::vector<int>& p = row < V ? plan.prefix : plan.unconditioned_prefix;
    prefixes.insert(prefixes.end(), p.begin(), p.end());
  }
  std::vector<float> cond(static_cast<size_t>(R) * D);
  net.condition_embedding(prefixes.data(), R, cond.data());

  std::vector<float> ctx(static_cast<size_t>(R) * D);
  std::vector<int> bins, history(static_cast<size_t>(R) * std::max(A, 1) * C);
  std::vector<float> beat_rows;  // R x positions x features; the unconditioned rows: no beat
  std::vector<bool> has_history(R);
  std::vector<double> log_probs(static_cast<size_t>(R) * B);
  std::vector<int> sampled(V), frame_bins(C);
  std::vector<FeetOnFloor> feet;  // the contact step, per variation
  if (plan.feet_on_floor)
    for (int v = 0; v < V; ++v) feet.emplace_back(tok, plan.feet);
  const int sample_threads = resolve_threads(cache, net.threads());
  int cache_first = -1, cached_to = 0,
      slides = 0;  // the cache holds frames cache_first..cached_to-1

  // The beat features of timeline frames [a, b) for every row (zeros: no beat).
  auto beats_of = [&](int a, int b) -> const float* {
    if (!beats) return nullptr;
    const std::vector<float> f = beat_features(r.beats, fps, a, b - a);
    beat_rows.assign(static_cast<size_t>(R) * f.size(), 0.0f);
    for (int v = 0; v < V; ++v) std::copy(f.begin(), f.end(), beat_rows.begin() + v * f.size());
    return beat_rows.data();
  };

  // Frames [a, b) of every variation into the temporal cache; ctx then predicts frame b.
  // A refill at 64 variations is seconds of work: it runs in chunks of one forward call of
  // the temporal stack (BlockStack::kMaxRows rows, some 50 ms on one core), checking for
  // cancel before each and reporting progress (frames done so far) after each, so that the
  // UI hears from the run at least twice a second. The cache gives the same results however
  // its positions are split into calls.
  const int refill_chunk = BlockStack::max_positions(R);
  auto push = [&](int a, int b, int done) {
    for (int c0 = a; c0 < b; c0 += refill_chunk) {
      if (cancel && cancel->load()) throw Cancelled();
      const int c1 = std::min(b, c0 + refill_chunk);
      bins.clear();
      for (int row = 0; row < R; ++row) {
        const std::vector<int>& f = frames[row % V];
        bins.insert(bins.end(), f.begin() + static_cast<long>(c0) * C,
                    f.begin() + static_cast<long>(c1) * C);
      }
      TemporalExtras extras;
      extras.cond = cond.data();
      extras.beats = beats_of(c0 + 1, c1 + 1);  // the position of frame f predicts frame f + 1
      net.temporal_frames(cache, bins.data(), c1 - c0, ctx.data(), true, extras);
      if (progress && b - a > refill_chunk) progress(done, r.frames);
    }
  };

  for (int g = 0; g < r.frames; ++g) {
    if (cancel && cancel->load()) throw Cancelled();
    const int k = plan.prompt_frames + g;  // the frame to predict
    window.slide_for_frame(k);
    const int first = window.first_frame();
    if (first != cache_first) {  // (re)fill: prefix and the window's frames, batched
      if (cache_first >= 0) ++slides;
      cache.clear();
      TemporalExtras extras;
      std::vector<float> prefix_beats;
      if (beats) {  // the prefix's last position predicts the window's first frame
        prefix_beats.assign(static_cast<size_t>(R) * P * kBeatFeatures, 0.0f);
        const BeatFeatures f = beat_features(r.beats, fps, first);
        for (int v = 0; v < V; ++v)
          std::copy(f.begin(), f.end(),
                    prefix_beats.begin() + (static_cast<long>(v) * P + P - 1) * kBeatFeatures);
        extras.beats = prefix_beats.data();
      }
      net.temporal_tokens(cache, prefixes.data(), P, ctx.data(), true, extras);
      cache_first = cached_to = first;
      // The cache's making and the prefix, before a refill of several chunks: one report.
      if (progress && k - first > refill_chunk) progress(g, r.frames);
    }
    push(cached_to, k, g);
    cached_to = k;

    // The linear path's history: frames k-1 .. k-A, the window's oldest standing in.
    for (int row = 0; row < R; ++row) {
      const std::vector<int>& f = frames[row % V];
      has_history[row] = k > first;
      for (int a = 0; a < A && k > first; ++a) {
        const int src = std::max(first, k - 1 - a);
        std::copy(f.begin() + static_cast<long>(src) * C,
                  f.begin() + static_cast<long>(src + 1) * C,
                  history.begin() + (static_cast<size_t>(row) * A + a) * C);
      }
    }
    rows.begin(ctx.data(), history.data(), &has_history);
    for (int p = 0; p < C; ++p) {
      const int ch = order[p];
      const int known = plan.forced[static_cast<size_t>(g) * C + ch];
      if (known >= 0) {  // controlled: forced, never guided
        for (int row = 0; row < R; ++row) rows.set_bin(row, ch, known);
        continue;
      }
      rows.feed(p, log_probs.data());
      // Each variation draws with its own generator into its own row: any split over the
      // threads gives the same bins.
#pragma omp parallel for num_threads(V >= kMinRowsPerThreadSplit ? sample_threads : 1) \
    schedule(static)
      for (int v = 0; v < V; ++v) {
        const double* lc = log_probs.data() + static_cast<size_t>(v) * B;
        const double* lu = guided ? log_probs.data() + static_cast<size_t>(V + v) * B : nullptr;
        std::vector<Candidate> c = channel_candidates(lc, lu, B, plan.guidance);
        // No exception may leave an OpenMP region: a channel with no finite probability (a
        // broken network's NaN) is marked here and refused after the loop.
        sampled[v] = c.empty() ? -1 : sample_candidates(std::move(c), r.sampling, rngs[v]);
      }
      for (int v = 0; v < V; ++v)
        if (sampled[v] < 0)
          throw Error("generate: the model gave no finite probability for channel " +
                      std::to_string(ch) + " at generated frame " + std::to_string(g) +
                      " (variation " + std::to_string(v) +
                      "); its weights or its inputs hold NaN or infinities");
      for (int row = 0; row < R; ++row) rows.set_bin(row, ch, sampled[row % V]);
    }
    for (int v = 0; v < V; ++v) {
      for (int c = 0; c < C; ++c) frame_bins[c] = rows.bin(v, c);
      if (plan.feet_on_floor) feet[v].step(g, frame_bins.data());
      frames[v].insert(frames[v].end(), frame_bins.begin(), frame_bins.end());
    }
    if (progress) progress(g + 1, r.frames);
  }

  SampledFrames out;
  out.window_slides = slides;
  for (int v = 0; v < V; ++v)
    out.bins.emplace_back(frames[v].begin() + static_cast<long>(plan.prompt_frames) * C,
                          frames[v].end());
  for (const FeetOnFloor& f : feet) {
    out.solved.push_back(f.solved());
    out.contact.push_back(f.reports());
  }
  return out;
}

}  // namespace dancelm
