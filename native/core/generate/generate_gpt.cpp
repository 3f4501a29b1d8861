// Sampling with the flat GPT: one forward step per sampled token, every known token (the
// prompt, forced channels, separators) fed in batched passes.
#include <algorithm>

#include "base/error.h"
#include "generate/context_window.h"
#include "generate/generate_internal.h"

namespace dancelm {

SampledFrames sample_gpt(const Model& model, const GenerateRequest& r, const SamplingPlan& plan,
                         const ProgressCallback& progress, const std::atomic<bool>* cancel) {
  const Tokenizer& tok = model.tokenizer();
  const Transformer& net = model.transformer();
  const int P = tok.prefix_length(), tpf = tok.tokens_per_frame(), C = tok.channels();
  const int V = r.variations;
  ContextWindow window(net.config().block_size, P, tpf, r.keep_frames);

  // The known start of every variation: prefix, then the prompt's frames and separators.
  std::vector<int> start = plan.prefix;
  for (int f = 0; f < plan.prompt_frames; ++f) {
    start.insert(start.end(), plan.prompt_bins.begin() + static_cast<long>(f) * C,
                 plan.prompt_bins.begin() + static_cast<long>(f + 1) * C);
    start.push_back(tok.sep_id());
  }
  std::vector<std::vector<int>> seq(V, start);
  std::vector<Rng> rngs;
  for (int v = 0; v < V; ++v) rngs.emplace_back(variation_seed(r.seed, v));

  KVCache cache = net.new_cache(V);
  cache.set_threads(r.threads);
  int fed = 0;         // tokens of seq already in the cache (all variations alike)
  int cache_from = 0;  // window.first_token() when the cache was filled
  int slides = 0;
  std::vector<float> logits;
  std::vector<int> batch;
  const int vocab = net.config().vocab_size;

  // Feeds everything not yet in the cache, sliding the window when predicting the next
  // token would overflow it; leaves logits for the next token of each variation.
  auto feed_all = [&]() {
    if (cancel && cancel->load()) throw Cancelled();
    const int t = static_cast<int>(seq[0].size());
    window.slide_for_frame((t - P) / tpf);
    if (window.first_token() != cache_from) {
      cache.clear();
      cache_from = window.first_token();
      fed = 0;
      ++slides;
    }
    int n;
    batch.clear();
    if (fed == 0) {  // (re)fill: prefix and the window's frames in one batched pass
      n = P + (t - cache_from);
      for (int v = 0; v < V; ++v) {
        batch.insert(batch.end(), seq[v].begin(), seq[v].begin() + P);
        batch.insert(batch.end(), seq[v].begin() + cache_from, seq[v].end());
      }
    } else {
      n = t - fed;
      for (int v = 0; v < V; ++v) batch.insert(batch.end(), seq[v].begin() + fed, seq[v].end());
    }
    net.forward(cache, batch, n, Logits::kLast, &logits);
    fed = t;
  };

  for (int g = 0; g < r.frames; ++g) {
    for (int c = 0; c < C; ++c) {
      const int known = plan.forced[static_cast<size_t>(g) * C + c];
      if (known >= 0) {
        for (auto& s : seq) s.push_back(known);
        continue;
      }
      feed_all();
      for (int v = 0; v < V; ++v)
        seq[v].push_back(sample_token(logits.data() + static_cast<size_t>(v) * vocab, 0, tok.bins(),
                                      r.sampling, rngs[v]));
    }
    for (auto& s : seq) s.push_back(tok.sep_id());
    if (progress) progress(g + 1, r.frames);
  }

  SampledFrames out;
  out.window_slides = slides > 0 ? slides - 1 : 0;  // the first fill is not a slide
  for (int v = 0; v < V; ++v) {
    std::vector<int> bins;
    bins.reserve(static_cast<size_t>(r.frames) * C);
    for (int g = 0; g < r.frames; ++g) {
      const auto it = seq[v].begin() + static_cast<long>(start.size()) + static_cast<long>(g) * tpf;
      bins.insert(bins.end(), it, it + C);
    }
    out.bins.push_back(std::move(bins));
  }
  return out;
}

}  // namespace dancelm
