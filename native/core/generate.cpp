#include "generate.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "context_window.h"
#include "error.h"

namespace dancelm {

namespace {

std::string format_number(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", v);
  return text;
}

Clip at_tokenizer_fps(const Clip& clip, double fps) {
  return std::abs(clip.fps - fps) < 1e-9 ? clip : resample(clip, fps);
}

// forced[g * channels + c]: the bin of channel c in generated frame g, or -1 to sample.
std::vector<int> forced_bins(const Tokenizer& tok, const GenerateRequest& r, int prompt_frames) {
  const int C = tok.channels();
  std::vector<int> forced(static_cast<size_t>(r.frames) * C, -1);
  if (r.control_joints.empty()) return forced;
  if (!r.control) throw Error("controlled joints need a control clip with the animator's keys");
  validate_clip(*r.control, "control clip");
  const Clip control = at_tokenizer_fps(*r.control, tok.spec().fps);
  const std::vector<int> bins = tok.encode_frames(control);
  const int needed = prompt_frames + r.frames;
  if (control.frames() < needed)
    throw Error("the control clip has " + std::to_string(control.frames()) + " frames at " +
                format_number(tok.spec().fps) + " fps; controlling the generated range needs " +
                std::to_string(needed) + " (prompt " + std::to_string(prompt_frames) +
                " + generated " + std::to_string(r.frames) + ")");
  for (const auto& joint : r.control_joints)
    for (int c : controlled_channels(tok, joint))
      for (int g = 0; g < r.frames; ++g)
        forced[static_cast<size_t>(g) * C + c] =
            bins[static_cast<size_t>(prompt_frames + g) * C + c];
  return forced;
}

}  // namespace

std::vector<int> controlled_channels(const Tokenizer& tok, const std::string& joint) {
  if (joint == "root") {
    if (!tok.spec().root_channels)
      throw Error("cannot control 'root': this model's tokenizer has no root channels");
    return {0, 1, 2, 3};
  }
  return tok.joint_channels(joint);
}

Generation generate(const Model& model, const GenerateRequest& r,
                    const ProgressCallback& progress, const std::atomic<bool>* cancel) {
  const Tokenizer& tok = model.tokenizer();
  const Transformer& net = model.transformer();
  if (r.frames < 1) throw Error("frames must be at least 1, got " + std::to_string(r.frames));
  if (r.variations < 1 || r.variations > 64)
    throw Error("variations must be between 1 and 64, got " + std::to_string(r.variations));
  r.sampling.validate();

  const int P = tok.prefix_length(), tpf = tok.tokens_per_frame(), C = tok.channels();
  const int V = r.variations;
  ContextWindow window(net.config().block_size, P, tpf, r.keep_frames);

  // The known start of every variation: prefix, then the prompt's frames and separators.
  std::vector<int> start = tok.prefix(r.conditions);
  RootState root;
  int prompt_frames = 0;
  if (r.prompt) {
    validate_clip(*r.prompt, "prompt");
    const Clip prompt = at_tokenizer_fps(*r.prompt, tok.spec().fps);
    prompt_frames = prompt.frames();
    if (prompt_frames > 0) {
      const std::vector<int> bins = tok.encode_frames(prompt);
      for (int f = 0; f < prompt_frames; ++f) {
        start.insert(start.end(), bins.begin() + static_cast<long>(f) * C,
                     bins.begin() + static_cast<long>(f + 1) * C);
        start.push_back(tok.sep_id());
      }
      root = root_state_at(prompt, prompt_frames - 1);
    }
  }
  const std::vector<int> forced = forced_bins(tok, r, prompt_frames);

  std::vector<std::vector<int>> seq(V, start);
  std::vector<Rng> rngs;
  for (int v = 0; v < V; ++v) rngs.emplace_back(variation_seed(r.seed, v));

  KVCache cache(net.config(), V);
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
      const int known = forced[static_cast<size_t>(g) * C + c];
      if (known >= 0) {
        for (auto& s : seq) s.push_back(known);
        continue;
      }
      feed_all();
      for (int v = 0; v < V; ++v)
        seq[v].push_back(sample_token(logits.data() + static_cast<size_t>(v) * vocab, 0,
                                      tok.bins(), r.sampling, rngs[v]));
    }
    for (auto& s : seq) s.push_back(tok.sep_id());  // the grammar: SEP closes every frame
    if (progress) progress(g + 1, r.frames);
  }
  if (cancel && cancel->load()) throw Cancelled();

  Generation out;
  out.prompt_frames = prompt_frames;
  out.window_slides = slides > 0 ? slides - 1 : 0;  // the first fill is not a slide
  const size_t generated_from = start.size();
  for (int v = 0; v < V; ++v) {
    std::vector<int> ids(seq[v].begin() + static_cast<long>(generated_from), seq[v].end());
    out.clips.push_back(tok.decode(ids, root));
    out.tokens.push_back(std::move(ids));
  }
  return out;
}

}  // namespace dancelm
