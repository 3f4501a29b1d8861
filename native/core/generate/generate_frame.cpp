// Sampling with the frame-level model: one temporal step per frame (the prompt in one
// batched pass), then the channel decoder over the frame's channels in order, controlled
// channels first so that every sampled channel sees the animator's keys of the same frame.
// Every variation of the batch runs each step together.
#include <algorithm>

#include "context_window.h"
#include "error.h"
#include "generate_internal.h"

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
  // One temporal position per frame: the flat rule with one token per frame.
  ContextWindow window(fc.temporal_positions(), P, 1, r.keep_frames);

  std::vector<std::vector<int>> frames(V, plan.prompt_bins);  // every frame so far, per variation
  std::vector<Rng> rngs;
  for (int v = 0; v < V; ++v) rngs.emplace_back(variation_seed(r.seed, v));
  KVCache cache = net.new_temporal_cache(V);
  cache.set_threads(r.threads);
  DecodeRows rows(net, V, controlled_first(C, plan.controlled));
  rows.set_threads(r.threads);
  const std::vector<int>& order = rows.order();

  std::vector<float> ctx(static_cast<size_t>(V) * D);
  std::vector<int> prefixes, bins, history(static_cast<size_t>(V) * std::max(A, 1) * C);
  std::vector<bool> has_history(V);
  std::vector<double> log_probs(static_cast<size_t>(V) * B);
  std::vector<int> sampled(V);
  const int sample_threads = resolve_threads(cache, net.threads());
  int cache_first = -1, cached_to = 0,
      slides = 0;  // the cache holds frames cache_first..cached_to-1

  // Frames [a, b) of every variation into the temporal cache; ctx then predicts frame b.
  // In chunks of about kRefillRows rows (a quarter of a second or so on one core), checking
  // for cancel between them and reporting progress (frames done so far) after each when
  // there are several: the window's refill at 64 variations is seconds of work. The cache
  // gives the same results however its positions are split into calls.
  constexpr int kRefillRows = 1024;
  const int refill_chunk = std::max(1, kRefillRows / V);
  auto push = [&](int a, int b, int done) {
    for (int c0 = a; c0 < b; c0 += refill_chunk) {
      if (cancel && cancel->load()) throw Cancelled();
      const int c1 = std::min(b, c0 + refill_chunk);
      bins.clear();
      for (int v = 0; v < V; ++v)
        bins.insert(bins.end(), frames[v].begin() + static_cast<long>(c0) * C,
                    frames[v].begin() + static_cast<long>(c1) * C);
      net.temporal_frames(cache, bins.data(), c1 - c0, ctx.data(), true);
      if (progress && b - a > refill_chunk && c1 < b) progress(done, r.frames);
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
      prefixes.clear();
      for (int v = 0; v < V; ++v)
        prefixes.insert(prefixes.end(), plan.prefix.begin(), plan.prefix.end());
      net.temporal_tokens(cache, prefixes.data(), P, ctx.data(), true);
      cache_first = cached_to = first;
    }
    push(cached_to, k, g);
    cached_to = k;

    // The linear path's history: frames k-1 .. k-A, the window's oldest standing in.
    for (int v = 0; v < V; ++v) {
      has_history[v] = k > first;
      for (int a = 0; a < A && k > first; ++a) {
        const int f = std::max(first, k - 1 - a);
        std::copy(frames[v].begin() + static_cast<long>(f) * C,
                  frames[v].begin() + static_cast<long>(f + 1) * C,
                  history.begin() + (static_cast<size_t>(v) * A + a) * C);
      }
    }
    rows.begin(ctx.data(), history.data(), &has_history);
    for (int p = 0; p < C; ++p) {
      const int ch = order[p];
      const int known = plan.forced[static_cast<size_t>(g) * C + ch];
      if (known >= 0) {
        for (int v = 0; v < V; ++v) rows.set_bin(v, ch, known);
        continue;
      }
      rows.feed(p, log_probs.data());
      // Each variation draws with its own generator into its own row: any split over the
      // threads gives the same bins.
#pragma omp parallel for num_threads(V >= kMinRowsPerThreadSplit ? sample_threads : 1) \
    schedule(static)
      for (int v = 0; v < V; ++v) {
        thread_local std::vector<float> logits;
        logits.resize(B);
        const double* lp = log_probs.data() + static_cast<size_t>(v) * B;
        for (int b = 0; b < B; ++b) logits[b] = static_cast<float>(lp[b]);
        sampled[v] = sample_token(logits.data(), 0, B, r.sampling, rngs[v]);
      }
      for (int v = 0; v < V; ++v) rows.set_bin(v, ch, sampled[v]);
    }
    for (int v = 0; v < V; ++v)
      for (int c = 0; c < C; ++c) frames[v].push_back(rows.bin(v, c));
    if (progress) progress(g + 1, r.frames);
  }

  SampledFrames out;
  out.window_slides = slides;
  for (int v = 0; v < V; ++v)
    out.bins.emplace_back(frames[v].begin() + static_cast<long>(plan.prompt_frames) * C,
                          frames[v].end());
  return out;
}

}  // namespace dancelm
