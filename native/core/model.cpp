#include "model.h"

#include <nlohmann/json.hpp>

namespace dancelm {

std::shared_ptr<const Model> Model::load(const std::string& path, kernels::Precision weights) {
  return std::make_shared<const Model>(path, read_model_file(path), weights);
}

Model::Model(const std::string& path, ModelFile file, kernels::Precision weights)
    : path_(path),
      format_version_(file.format_version),
      tokenizer_(file.tokenizer),
      transformer_(file.config, std::move(file.tensors), path, weights),
      provenance_json_(file.provenance_json),
      conditioning_labels_(std::move(file.conditioning_labels)) {}

int Model::window_frames() const {
  return (config().block_size - tokenizer_.prefix_length()) / tokenizer_.tokens_per_frame();
}

std::string Model::info_json() const {
  const ModelConfig& c = config();
  const TokenizerSpec& spec = tokenizer_.spec();
  nlohmann::json j;
  j["path"] = path_;
  j["format_version"] = format_version_;
  j["config"] = nlohmann::json::parse(c.to_json());
  j["parameters"] = transformer_.parameter_count();
  j["weight_bytes"] = transformer_.weight_bytes();
  j["weights"] = transformer_.weight_precision() == kernels::Precision::kBf16 ? "bf16" : "fp32";
  j["window_tokens"] = c.block_size;
  j["window_frames"] = window_frames();
  j["window_seconds"] = window_frames() / spec.fps;
  j["tokenizer"] = nlohmann::json::parse(spec.to_json());
  j["tokens_per_frame"] = tokenizer_.tokens_per_frame();
  j["vocabulary"] = {{"size", tokenizer_.vocab_size()},
                     {"bins", tokenizer_.bins()},
                     {"sep_id", tokenizer_.sep_id()},
                     {"bos_id", tokenizer_.bos_id()},
                     {"conditioning", spec.conditions}};
  j["provenance"] = nlohmann::json::parse(provenance_json_);
  j["conditioning_labels"] = nlohmann::json::parse(condition_labels_json(conditioning_labels_));
  return j.dump();
}

}  // namespace dancelm
