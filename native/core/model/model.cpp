#include "model/model.h"

#include <nlohmann/json.hpp>

#include "base/error.h"

namespace dancelm {

std::shared_ptr<const Model> Model::load(const std::string& path, kernels::Precision weights) {
  return std::make_shared<const Model>(path, read_model_file(path), weights);
}

Model::Model(const std::string& path, ModelFile file, kernels::Precision weights)
    : path_(path),
      format_version_(file.format_version),
      recommended_guidance_(file.recommended_guidance),
      architecture_(file.architecture),
      tokenizer_(file.tokenizer),
      weights_(weights),
      provenance_json_(file.provenance_json),
      conditioning_labels_(std::move(file.conditioning_labels)) {
  if (architecture_ == Architecture::kFrame) {
    frame_model_ = std::make_unique<FrameModel>(file.frame_config, std::move(file.tensors), path,
                                                weights, file.tokenizer.root_channel_offset());
    config_json_ = file.frame_config.to_json();
  } else {
    transformer_ =
        std::make_unique<Transformer>(file.config, std::move(file.tensors), path, weights);
    nlohmann::json j = nlohmann::json::parse(file.config.to_json());
    j["architecture"] = "gpt";
    config_json_ = j.dump();
  }
}

const Transformer& Model::transformer() const {
  if (!transformer_)
    throw Error(path_ + ": this is a frame-level model, not a flat GPT (no token-level decoder)");
  return *transformer_;
}

const FrameModel& Model::frame_model() const {
  if (!frame_model_) throw Error(path_ + ": this is a flat GPT, not a frame-level model");
  return *frame_model_;
}

bool Model::has_beat_inputs() const { return frame_model_ && frame_model_->config().beat_inputs; }

int64_t Model::parameter_count() const {
  return frame_model_ ? frame_model_->parameter_count() : transformer_->parameter_count();
}

int64_t Model::step_weight_bytes() const {
  return frame_model_ ? frame_model_->step_weight_bytes() : transformer_->step_weight_bytes();
}

int Model::window_frames() const {
  if (frame_model_) return frame_model_->config().block_frames;
  return (transformer_->config().block_size - tokenizer_.prefix_length()) /
         tokenizer_.tokens_per_frame();
}

std::string Model::info_json() const {
  const TokenizerSpec& spec = tokenizer_.spec();
  nlohmann::json j;
  j["path"] = path_;
  j["format_version"] = format_version_;
  j["architecture"] = architecture_name(architecture_);
  j["config"] = nlohmann::json::parse(config_json_);
  j["parameters"] = parameter_count();
  j["weight_bytes"] = weight_bytes();
  j["weights"] = weights_ == kernels::Precision::kBf16 ? "bf16" : "fp32";
  j["window_tokens"] = transformer_ ? transformer_->config().block_size
                                    : frame_model_->config().temporal_positions();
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
  j["sampling_defaults"] = {{"guidance", recommended_guidance_}};
  j["beat_inputs"] = has_beat_inputs();
  j["contact_channels"] = has_contact_channels();
  return j.dump();
}

}  // namespace dancelm
