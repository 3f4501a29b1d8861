#include "generate/score.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "base/error.h"
#include "generate/cancelled.h"
#include "generate/context_window.h"
#include "tokens/controlled_channels.h"

namespace dancelm {

namespace {

// -log2 softmax(logits)[id]
double bits_of(const float* logits, int vocab, int id) {
  float top = logits[0];
  for (int i = 1; i < vocab; ++i) top = std::max(top, logits[i]);
  double total = 0.0;
  for (int i = 0; i < vocab; ++i) total += std::exp(static_cast<double>(logits[i] - top));
  const double log_p = static_cast<double>(logits[id] - top) - std::log(total);
  return -log_p / std::log(2.0);
}

}  // namespace

std::string ScoreReport::to_json(bool with_tokens) const {
  nlohmann::ordered_json j;  // keeps the joints in channel order
  j["frames"] = frames;
  j["tokens"] = tokens;
  j["total_bits"] = total_bits;
  j["bits_per_frame"] = bits_per_frame;
  j["bits_per_token"] = bits_per_token;
  nlohmann::ordered_json joints = nlohmann::ordered_json::object();
  for (const auto& [name, bits] : per_joint) joints[name] = bits;
  j["per_joint_bits_per_frame"] = joints;
  if (has_contact) j["bits_per_frame_without_contact"] = bits_per_frame_without_contact;
  j["separator_bits_per_frame"] = separator_bits_per_frame;
  j["window_slides"] = window_slides;
  if (with_tokens) j["token_bits"] = token_bits;
  return j.dump();
}

std::vector<double> score_tokens_gpt(const Model& model, const std::vector<int>& seq,
                                     const std::atomic<bool>* cancel, int keep_frames, int threads,
                                     int* window_slides) {
  const Tokenizer& tok = model.tokenizer();
  const Transformer& net = model.transformer();
  const int P = tok.prefix_length(), tpf = tok.tokens_per_frame();
  const int total = static_cast<int>(seq.size());
  const int frames = (total - P) / tpf;
  const int vocab = net.config().vocab_size;

  ContextWindow window(net.config().block_size, P, tpf, keep_frames);
  KVCache cache = net.new_cache(1);
  cache.set_threads(threads);
  std::vector<float> logits, last(vocab);
  std::vector<int> batch;
  std::vector<double> bits;
  bits.reserve(total - P);
  int slides = 0;

  // Fill: prefix + the window's tokens before t; `last` then predicts seq[t].
  auto fill_for = [&](int t) {
    if (cancel && cancel->load()) throw Cancelled();
    cache.clear();
    batch.assign(seq.begin(), seq.begin() + P);
    batch.insert(batch.end(), seq.begin() + window.first_token(), seq.begin() + t);
    net.forward(cache, batch, static_cast<int>(batch.size()), Logits::kLast, &logits);
    std::copy(logits.begin(), logits.end(), last.begin());
  };

  fill_for(P);  // `last` predicts the first token of frame 0
  for (int k = 0; k < frames; ++k) {
    const int t0 = P + k * tpf;
    if (window.slide_for_frame(k)) {
      ++slides;
      fill_for(t0);
    }
    bits.push_back(bits_of(last.data(), vocab, seq[t0]));
    // Feed the frame's tokens: row j predicts seq[t0 + j + 1]. The separator goes in too
    // when the next frame will use this same window (room left), predicting its first token.
    const bool next_here = k + 1 < frames && cache.length() + tpf <= net.config().block_size;
    const int n = next_here ? tpf : tpf - 1;
    if (cancel && cancel->load()) throw Cancelled();
    batch.assign(seq.begin() + t0, seq.begin() + t0 + n);
    net.forward(cache, batch, n, Logits::kAll, &logits);
    for (int j = 0; j + 1 < tpf; ++j)
      bits.push_back(
          bits_of(logits.data() + static_cast<size_t>(j) * vocab, vocab, seq[t0 + j + 1]));
    if (next_here) std::copy(logits.end() - vocab, logits.end(), last.begin());
  }
  *window_slides = slides;
  return bits;
}

ScoreReport score(const Model& model, const Clip& clip, const Conditions& conditions,
                  const std::atomic<bool>* cancel, int keep_frames, int threads,
                  const std::vector<std::string>& first_joints, const BeatRequest& beats) {
  const Tokenizer& tok = model.tokenizer();
  if (beats.any() && !model.has_beat_inputs())
    throw Error(std::string("bpm / beat_frames / frame_bpm: this model has no beat inputs") +
                (model.architecture() == Architecture::kGpt ? " (a flat GPT)" : ""));
  validate_clip(clip, "clip to score");
  const std::vector<int> seq = tok.encode(clip, conditions);
  const int P = tok.prefix_length(), tpf = tok.tokens_per_frame(), C = tok.channels();
  const int frames = (static_cast<int>(seq.size()) - P) / tpf;
  if (frames < 1) throw Error("the clip to score has no frames at the model's fps");
  int slides = 0;
  std::vector<double> bits;
  if (model.architecture() == Architecture::kFrame) {
    // The first joints' channels (in channel order), then the rest.
    std::vector<int> first;
    for (const auto& joint : first_joints)
      for (int c : controlled_channels(tok, joint)) first.push_back(c);
    std::sort(first.begin(), first.end());
    first.erase(std::unique(first.begin(), first.end()), first.end());
    std::vector<int> order = first;
    for (int c = 0; c < C; ++c)
      if (!std::binary_search(first.begin(), first.end(), c)) order.push_back(c);
    beats.validate(frames);
    bits = score_tokens_frame(model, seq, order, cancel, keep_frames, threads, &slides, beats);
  } else {
    if (!first_joints.empty())
      throw Error(
          "a channel order (first_joints) needs a frame-level model; this one is a "
          "flat GPT, which always predicts channels in the canonical order");
    bits = score_tokens_gpt(model, seq, cancel, keep_frames, threads, &slides);
  }

  ScoreReport report;
  report.frames = frames;
  report.tokens = static_cast<int>(bits.size());
  report.token_bits = bits;
  report.window_slides = slides;
  for (double b : bits) report.total_bits += b;
  report.bits_per_frame = report.total_bits / frames;
  report.bits_per_token = report.total_bits / report.tokens;
  std::vector<double> channel_bits(C + 1, 0.0);  // index C: separator
  for (size_t i = 0; i < bits.size(); ++i) channel_bits[i % tpf] += bits[i];
  if (tok.contact_channels() > 0) {
    double b = 0.0;
    for (int c = 0; c < tok.contact_channels(); ++c) b += channel_bits[c];
    report.per_joint.emplace_back("contact", b / frames);
    report.has_contact = true;
    report.bits_per_frame_without_contact = report.bits_per_frame - b / frames;
  }
  if (tok.spec().root_channels) {
    double b = 0.0;
    for (int c : controlled_channels(tok, "root")) b += channel_bits[c];
    report.per_joint.emplace_back("root", b / frames);
  }
  for (const auto& joint : tok.spec().joints) {
    double b = 0.0;
    for (int c : tok.joint_channels(joint)) b += channel_bits[c];
    report.per_joint.emplace_back(joint, b / frames);
  }
  report.separator_bits_per_frame = channel_bits[C] / frames;
  return report;
}

}  // namespace dancelm
