#include "model/model_config.h"

#include <limits>
#include <nlohmann/json.hpp>

#include "base/error.h"
#include "model/config_json.h"

namespace dancelm {

nlohmann::json parse_model_config(const std::string& json_text, const std::string& what) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(json_text);
  } catch (const nlohmann::json::exception& e) {
    throw Error(what + ": model_config is not valid JSON: " + e.what());
  }
  if (!j.is_object()) throw Error(what + ": model_config is not a JSON object");
  return j;
}

std::string ModelConfig::to_json() const {
  nlohmann::json j = {{"vocab_size", vocab_size},
                      {"block_size", block_size},
                      {"n_layer", n_layer},
                      {"n_head", n_head},
                      {"n_embd", n_embd}};
  return j.dump();
}

ModelConfig ModelConfig::from_json(const std::string& json_text, const std::string& what) {
  nlohmann::json j = parse_model_config(json_text, what);
  auto field = [&](const char* name) {
    if (!j.contains(name)) throw Error(what + ": model_config lacks '" + name + "'");
    const auto& v = j[name];
    if (!v.is_number_integer() || v.get<int64_t>() <= 0 || v.get<int64_t>() > (1 << 24))
      throw Error(what + ": model_config '" + name + "' must be a positive integer, got " +
                  v.dump());
    return v.get<int>();
  };
  ModelConfig c;
  c.vocab_size = field("vocab_size");
  c.block_size = field("block_size");
  c.n_layer = field("n_layer");
  c.n_head = field("n_head");
  c.n_embd = field("n_embd");
  c.validate(what);
  return c;
}

void ModelConfig::validate(const std::string& what) const {
  if (vocab_size <= 0 || block_size <= 0 || n_layer <= 0 || n_head <= 0 || n_embd <= 0)
    throw Error(what + ": model_config sizes must be positive");
  if (n_embd % n_head != 0)
    throw Error(what + ": model_config n_embd (" + std::to_string(n_embd) +
                ") is not divisible by n_head (" + std::to_string(n_head) + ")");
}

std::vector<ExpectedTensor> block_tensors(const std::string& prefix, int layers, int64_t C) {
  std::vector<ExpectedTensor> out;
  for (int i = 0; i < layers; ++i) {
    const std::string p = prefix + std::to_string(i) + ".";
    out.push_back({p + "ln_1.weight", {C}});
    out.push_back({p + "ln_1.bias", {C}});
    out.push_back({p + "attn.c_attn.weight", {3 * C, C}});
    out.push_back({p + "attn.c_attn.bias", {3 * C}});
    out.push_back({p + "attn.c_proj.weight", {C, C}});
    out.push_back({p + "attn.c_proj.bias", {C}});
    out.push_back({p + "ln_2.weight", {C}});
    out.push_back({p + "ln_2.bias", {C}});
    out.push_back({p + "mlp.c_fc.weight", {4 * C, C}});
    out.push_back({p + "mlp.c_fc.bias", {4 * C}});
    out.push_back({p + "mlp.c_proj.weight", {C, 4 * C}});
    out.push_back({p + "mlp.c_proj.bias", {C}});
  }
  return out;
}

std::vector<ExpectedTensor> expected_tensors(const ModelConfig& c) {
  const int64_t C = c.n_embd;
  std::vector<ExpectedTensor> out = {
      {"transformer.wte.weight", {c.vocab_size, C}},
      {"transformer.wpe.weight", {c.block_size, C}},
  };
  for (auto& t : block_tensors("transformer.h.", c.n_layer, C)) out.push_back(std::move(t));
  out.push_back({"transformer.ln_f.weight", {C}});
  out.push_back({"transformer.ln_f.bias", {C}});
  return out;
}

int64_t parameter_count(const ModelConfig& config) {
  // The tensors of expected_tensors(): embeddings, per layer 12 C^2 + 13 C, final LayerNorm.
  // In 128 bits: each field may be up to 2^24, so a lying config overflows 64.
  const __int128 C = config.n_embd;
  const __int128 n = static_cast<__int128>(config.vocab_size) * C +
                     static_cast<__int128>(config.block_size) * C +
                     static_cast<__int128>(config.n_layer) * (12 * C * C + 13 * C) + 2 * C;
  const __int128 most = std::numeric_limits<int64_t>::max();
  return static_cast<int64_t>(n > most ? most : n);
}

}  // namespace dancelm
