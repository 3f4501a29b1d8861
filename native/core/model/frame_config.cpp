#include "model/frame_config.h"

#include <algorithm>
#include <iterator>
#include <limits>
#include <nlohmann/json.hpp>
#include <utility>

#include "base/error.h"
#include "model/config_json.h"

namespace dancelm {

namespace {

constexpr const char* kIntFields[] = {
    "vocab_size", "channels", "bins",      "prefix",   "block_frames", "n_layer",  "n_head",
    "n_embd",     "bin_embd", "dec_layer", "dec_head", "dec_embd",     "mixtures", "linear_frames"};

}  // namespace

std::string FrameConfig::to_json() const {
  nlohmann::ordered_json j = {
      {"architecture", "frame"}, {"vocab_size", vocab_size},
      {"channels", channels},    {"bins", bins},
      {"prefix", prefix},        {"block_frames", block_frames},
      {"n_layer", n_layer},      {"n_head", n_head},
      {"n_embd", n_embd},        {"bin_embd", bin_embd},
      {"dec_layer", dec_layer},  {"dec_head", dec_head},
      {"dec_embd", dec_embd},    {"mixtures", mixtures},
      {"softmax", softmax},      {"linear_frames", linear_frames},
  };
  // The fields of format version 3 only where they are used, so that the config of an
  // older file reads back as that file has it.
  if (uses_version_3()) {
    j["frame_conditions"] = frame_conditions;
    j["beat_inputs"] = beat_inputs;
    j["contact_head"] = contact_head;
  }
  return j.dump();
}

FrameConfig FrameConfig::from_json(const std::string& json_text, const std::string& what,
                                   int format_version) {
  nlohmann::json j = parse_model_config(json_text, what);
  if (j.value("architecture", std::string()) != "frame")
    throw Error(what + ": model_config 'architecture' is not \"frame\"");
  FrameConfig c;
  int* targets[] = {&c.vocab_size, &c.channels, &c.bins,     &c.prefix,       &c.block_frames,
                    &c.n_layer,    &c.n_head,   &c.n_embd,   &c.bin_embd,     &c.dec_layer,
                    &c.dec_head,   &c.dec_embd, &c.mixtures, &c.linear_frames};
  for (size_t i = 0; i < std::size(kIntFields); ++i) {
    const char* name = kIntFields[i];
    if (!j.contains(name)) throw Error(what + ": model_config lacks '" + name + "'");
    const auto& v = j[name];
    const bool may_be_zero =
        std::string(name) == "mixtures" || std::string(name) == "linear_frames";
    if (!v.is_number_integer() || v.get<int64_t>() < (may_be_zero ? 0 : 1) ||
        v.get<int64_t>() > (1 << 20))
      throw Error(what + ": model_config '" + name + "' must be an integer " +
                  (may_be_zero ? "from 0" : "from 1") + " to 1048576, got " + v.dump());
    *targets[i] = v.get<int>();
  }
  if (!j.contains("softmax")) throw Error(what + ": model_config lacks 'softmax'");
  if (!j["softmax"].is_boolean())
    throw Error(what + ": model_config 'softmax' must be true or false, got " +
                j["softmax"].dump());
  c.softmax = j["softmax"].get<bool>();
  // The fields of format version 3: optional (absent: false), refused in older files.
  const std::pair<const char*, bool*> options[] = {{"frame_conditions", &c.frame_conditions},
                                                   {"beat_inputs", &c.beat_inputs},
                                                   {"contact_head", &c.contact_head}};
  std::string too_new;
  for (const auto& [name, target] : options)
    if (j.contains(name)) too_new += (too_new.empty() ? "'" : ", '") + std::string(name) + "'";
  if (!too_new.empty() && format_version < 3)
    throw Error(what + ": model_config " + too_new + " came with format_version 3, the file says " +
                std::to_string(format_version));
  for (const auto& [name, target] : options) {
    if (!j.contains(name)) continue;
    if (!j[name].is_boolean())
      throw Error(what + ": model_config '" + name + "' must be true or false, got " +
                  j[name].dump());
    *target = j[name].get<bool>();
  }
  static const std::vector<std::string> known = [] {
    std::vector<std::string> k(std::begin(kIntFields), std::end(kIntFields));
    for (const char* name :
         {"softmax", "architecture", "frame_conditions", "beat_inputs", "contact_head"})
      k.push_back(name);
    return k;
  }();
  for (auto it = j.begin(); it != j.end(); ++it)
    if (std::find(known.begin(), known.end(), it.key()) == known.end())
      throw Error(what + ": model_config has an unknown field '" + it.key() + "'");
  c.validate(what);
  return c;
}

void FrameConfig::validate(const std::string& what) const {
  auto positive = [&](int v, const char* name) {
    if (v <= 0) throw Error(what + ": model_config '" + name + "' must be positive");
  };
  positive(vocab_size, "vocab_size");
  positive(channels, "channels");
  positive(prefix, "prefix");
  positive(block_frames, "block_frames");
  positive(n_layer, "n_layer");
  positive(n_head, "n_head");
  positive(n_embd, "n_embd");
  positive(bin_embd, "bin_embd");
  positive(dec_layer, "dec_layer");
  positive(dec_head, "dec_head");
  positive(dec_embd, "dec_embd");
  if (bins < 2) throw Error(what + ": model_config 'bins' must be at least 2");
  if (n_embd % n_head)
    throw Error(what + ": model_config n_embd (" + std::to_string(n_embd) +
                ") is not divisible by n_head (" + std::to_string(n_head) + ")");
  if (dec_embd % dec_head)
    throw Error(what + ": model_config dec_embd (" + std::to_string(dec_embd) +
                ") is not divisible by dec_head (" + std::to_string(dec_head) + ")");
  if (mixtures < 0 || linear_frames < 0)
    throw Error(what + ": model_config 'mixtures' and 'linear_frames' must be >= 0");
  if (mixtures > 64) throw Error(what + ": model_config 'mixtures' must be at most 64");
  if (mixtures == 0 && !softmax)
    throw Error(what + ": model_config needs 'mixtures' > 0 or 'softmax' true");
  if (frame_conditions && condition_tokens() < 1)
    throw Error(what + ": model_config 'frame_conditions' needs conditioning tokens");
  if (contact_head && channels < kContactHeadChannels)
    throw Error(what + ": model_config 'contact_head' needs the two contact channels");
  // A bound on the whole model before anything is allocated or listed: 2^32 parameters,
  // counted in floating point so that no product of sizes can overflow.
  const double D = n_embd, d = dec_embd, C = channels, B = bins;
  const double params = n_layer * (12 * D * D + 13 * D) + dec_layer * (12 * d * d + 13 * d) +
                        double(vocab_size) * D + B * bin_embd + D * C * bin_embd + D * C +
                        double(temporal_positions()) * D + d * D + 6 * C * d + B * d +
                        3.0 * mixtures * d + B * d + C * C * (linear_frames + 1) +
                        double(vocab_size) * D + kBeatFeatures * D + 3.0 * d;
  if (params > 4294967296.0)
    throw Error(what + ": model_config describes about " + std::to_string(params) +
                " parameters, more than this reader accepts (4294967296)");
}

std::vector<ExpectedTensor> expected_tensors(const FrameConfig& c) {
  const int64_t C = c.channels, D = c.n_embd, d = c.dec_embd, B = c.bins;
  std::vector<ExpectedTensor> out = {
      {"dec_start", {d}},
  };
  if (c.linear_frames) {
    out.push_back({"loc_hist", {C, static_cast<int64_t>(c.linear_frames) * C}});
    out.push_back({"loc_intra", {C, C}});
  }
  out.push_back({"loc_bias", {C}});
  out.push_back({"log_scale", {C}});
  out.push_back({"temporal.wte.weight", {c.vocab_size, D}});
  out.push_back({"temporal.bin_emb.weight", {B, c.bin_embd}});
  out.push_back({"temporal.frame_in.weight", {D, C * c.bin_embd}});
  out.push_back({"temporal.frame_in.bias", {D}});
  out.push_back({"temporal.value_in.weight", {D, C}});
  out.push_back({"temporal.wpe.weight", {c.temporal_positions(), D}});
  for (auto& t : block_tensors("temporal.h.", c.n_layer, D)) out.push_back(std::move(t));
  out.push_back({"temporal.ln_f.weight", {D}});
  out.push_back({"temporal.ln_f.bias", {D}});
  out.push_back({"decoder.ctx_in.weight", {d, D}});
  out.push_back({"decoder.ctx_in.bias", {d}});
  for (const char* name : {"query", "wpe", "loc_in"})
    out.push_back({std::string("decoder.") + name + ".weight", {C, d}});
  out.push_back({"decoder.prev_bin.weight", {B, d}});
  for (const char* name : {"prev_chan", "prev_value"})
    out.push_back({std::string("decoder.") + name + ".weight", {C, d}});
  for (auto& t : block_tensors("decoder.h.", c.dec_layer, d)) out.push_back(std::move(t));
  out.push_back({"decoder.ln_f.weight", {d}});
  out.push_back({"decoder.ln_f.bias", {d}});
  if (c.mixtures) {
    out.push_back({"head_mix.weight", {3 * static_cast<int64_t>(c.mixtures), d}});
    out.push_back({"head_mix.bias", {3 * static_cast<int64_t>(c.mixtures)}});
  }
  if (c.softmax) {
    out.push_back({"head_logits.weight", {B, d}});
    out.push_back({"head_logits.bias", {B}});
  }
  if (c.frame_conditions) out.push_back({"temporal.cond_in.weight", {c.condition_tokens(), D}});
  if (c.beat_inputs) out.push_back({"temporal.beat_in.weight", {D, kBeatFeatures}});
  if (c.contact_head) {
    out.push_back({"head_contact.weight", {kContactHeadChannels, d}});
    out.push_back({"head_contact.bias", {kContactHeadChannels}});
  }
  return out;
}

int64_t parameter_count(const FrameConfig& c) {
  // The tensors of expected_tensors(), counted without listing them: a header may claim a
  // million layers, and the reader bounds the claim by the file's size before it lists
  // anything. In 128 bits, so that no product of fields up to 2^20 overflows.
  using Wide = __int128;
  const Wide C = c.channels, D = c.n_embd, d = c.dec_embd, B = c.bins, M = c.mixtures;
  auto block = [](Wide width) { return 12 * width * width + 13 * width; };
  Wide n = d;                                                       // dec_start
  if (c.linear_frames) n += C * Wide(c.linear_frames) * C + C * C;  // loc_hist, loc_intra
  n += 2 * C;                                                       // loc_bias, log_scale
  n += Wide(c.vocab_size) * D + B * c.bin_embd + D * C * c.bin_embd + D + D * C +
       Wide(c.temporal_positions()) * D;           // temporal inputs
  n += Wide(c.n_layer) * block(D) + 2 * D;         // temporal blocks, ln_f
  n += d * D + d + 3 * C * d + B * d + 2 * C * d;  // decoder inputs
  n += Wide(c.dec_layer) * block(d) + 2 * d;       // decoder blocks, ln_f
  if (c.mixtures) n += 3 * M * d + 3 * M;
  if (c.softmax) n += B * d + B;
  if (c.frame_conditions) n += Wide(c.condition_tokens()) * D;
  if (c.beat_inputs) n += kBeatFeatures * D;
  if (c.contact_head) n += kContactHeadChannels * d + kContactHeadChannels;
  const Wide most = std::numeric_limits<int64_t>::max();
  return static_cast<int64_t>(n > most ? most : n);
}

}  // namespace dancelm
