#include "model/model_file.h"

#include <nlohmann/json.hpp>
#include <set>

#include "base/error.h"
#include "model/config_json.h"
#include "model/safetensors.h"

namespace dancelm {

const char* const kModelFormatName = "dancelm-model";

const char* architecture_name(Architecture a) {
  return a == Architecture::kFrame ? "frame" : "gpt";
}

namespace {

std::string shape_text(const std::vector<int64_t>& shape) {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

// The architecture a model_config names: "gpt" (also when absent, as in every version-1
// file) or "frame" (version 2 and later).
Architecture architecture_of(const std::string& config_text, const std::string& path,
                             int format_version) {
  const nlohmann::json j = parse_model_config(config_text, path);
  if (!j.contains("architecture")) return Architecture::kGpt;
  const auto& a = j["architecture"];
  if (a == "gpt") return Architecture::kGpt;
  if (a == "frame") {
    if (format_version < 2)
      throw Error(path +
                  ": model_config 'architecture' \"frame\" needs format_version 2 or "
                  "later, the file says " +
                  std::to_string(format_version));
    return Architecture::kFrame;
  }
  throw Error(path + ": model_config 'architecture' is " + a.dump() +
              ", expected \"gpt\" or \"frame\"");
}

// sampling_defaults (optional, version 3): a JSON object whose `guidance` is a number within
// the guidance limits, 1 for a flat GPT; other keys are left for newer readers.
double recommended_guidance(const SafetensorsFile& file, const ModelFile& model) {
  auto it = file.metadata.find("sampling_defaults");
  if (it == file.metadata.end()) return 1.0;
  const std::string& path = file.path;
  if (model.format_version < 3)
    throw Error(path + ": metadata 'sampling_defaults' needs format_version 3, the file says " +
                std::to_string(model.format_version));
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(it->second);
  } catch (const nlohmann::json::exception& e) {
    throw Error(path + ": metadata 'sampling_defaults' is not valid JSON: " + e.what());
  }
  if (!j.is_object()) throw Error(path + ": metadata 'sampling_defaults' is not a JSON object");
  if (!j.contains("guidance")) return 1.0;
  const auto& g = j["guidance"];
  if (!g.is_number() || !(g.get<double>() >= kGuidanceMin && g.get<double>() <= kGuidanceMax))
    throw Error(path + ": metadata 'sampling_defaults' field 'guidance' must be a number from " +
                std::to_string(kGuidanceMin) + " to " + std::to_string(kGuidanceMax) + ", got " +
                g.dump());
  const double guidance = g.get<double>();
  if (model.architecture != Architecture::kFrame && guidance != 1.0)
    throw Error(path + ": metadata 'sampling_defaults' field 'guidance' must be 1 for a flat GPT " +
                "(guidance needs the frame-level architecture), got " + g.dump());
  return guidance;
}

const std::string& metadata_field(const SafetensorsFile& file, const std::string& key) {
  auto it = file.metadata.find(key);
  if (it == file.metadata.end())
    throw Error(file.path + ": not a dancelm model file: metadata lacks '" + key + "'");
  return it->second;
}

}  // namespace

ModelFile read_model_file(const std::string& path) {
  const SafetensorsFile file = read_safetensors_header(path);
  ModelFile model;
  model.path = path;

  const std::string& format = metadata_field(file, "format");
  if (format != kModelFormatName)
    throw Error(path + ": not a dancelm model file: metadata 'format' is '" + format +
                "', expected '" + kModelFormatName + "'");
  const std::string& version = metadata_field(file, "format_version");
  try {
    size_t used = 0;
    model.format_version = std::stoi(version, &used);
    if (used != version.size()) throw std::invalid_argument("trailing characters");
  } catch (const std::exception&) {
    throw Error(path + ": metadata 'format_version' is '" + version + "', not an integer");
  }
  if (model.format_version > kModelFormatVersion)
    throw Error(path + ": model format version " + std::to_string(model.format_version) +
                " is newer than this dancelm reads (" + std::to_string(kModelFormatVersion) +
                "); update dancelm");
  if (model.format_version < 1)
    throw Error(path + ": metadata 'format_version' " + version + " is not a valid version");

  model.tokenizer_json = metadata_field(file, "tokenizer");
  model.tokenizer = TokenizerSpec::from_json(model.tokenizer_json, path + " (tokenizer)");
  if (model.tokenizer.version() >= 2 && model.format_version < 3)
    throw Error(path + ": a tokenizer spec with root_height 'floor' or contact channels needs " +
                "format_version 3, the file says " + std::to_string(model.format_version));
  const std::string& config_text = metadata_field(file, "model_config");
  model.architecture = architecture_of(config_text, path, model.format_version);
  if (model.tokenizer.contact_channels && model.architecture != Architecture::kFrame)
    throw Error(path + ": a tokenizer with contact channels needs the frame-level " +
                "architecture (model_config 'architecture' \"frame\")");
  const Tokenizer tokenizer(model.tokenizer);
  auto must_equal = [&](int got, int want, const char* field, const char* what) {
    if (got != want)
      throw Error(path + ": model_config " + field + " " + std::to_string(got) + " differs from " +
                  what + " " + std::to_string(want));
  };
  std::vector<ExpectedTensor> expected;
  if (model.architecture == Architecture::kFrame) {
    model.frame_config = FrameConfig::from_json(config_text, path, model.format_version);
    const FrameConfig& fc = model.frame_config;
    if (fc.contact_head && !model.tokenizer.contact_channels)
      throw Error(path + ": model_config 'contact_head' needs a tokenizer with contact channels");
    must_equal(fc.vocab_size, tokenizer.vocab_size(), "vocab_size",
               "the tokenizer's vocabulary of");
    must_equal(fc.channels, tokenizer.channels(), "channels", "the tokenizer's channel count");
    must_equal(fc.bins, tokenizer.bins(), "bins", "the tokenizer's bins");
    must_equal(fc.prefix, tokenizer.prefix_length(), "prefix", "the tokenizer's prefix length");
    // As for the flat model below: bounded by the file's size before the tensors are listed
    // (n_layer 2^20 of width 1 passes validate() and would list 12 million names).
    check_claimed_elements(
        file, static_cast<uint64_t>(parameter_count(fc)), 2,
        "model_config claims " + std::to_string(parameter_count(fc)) +
            " parameters (architecture frame, n_layer " + std::to_string(fc.n_layer) + ", n_embd " +
            std::to_string(fc.n_embd) + ", dec_layer " + std::to_string(fc.dec_layer) +
            ", dec_embd " + std::to_string(fc.dec_embd) + ")");
    expected = expected_tensors(fc);
  } else {
    model.config = ModelConfig::from_json(config_text, path);
    must_equal(model.config.vocab_size, tokenizer.vocab_size(), "vocab_size",
               "the tokenizer's vocabulary of");
    // Before expected_tensors() lists what the config implies: a config claiming far more
    // parameters than the file holds (F16/BF16 at least 2 bytes each) allocates nothing.
    const ModelConfig& c = model.config;
    check_claimed_elements(
        file, static_cast<uint64_t>(parameter_count(c)), 2,
        "model_config claims " + std::to_string(parameter_count(c)) + " parameters (n_layer " +
            std::to_string(c.n_layer) + ", n_embd " + std::to_string(c.n_embd) + ", vocab_size " +
            std::to_string(c.vocab_size) + ", block_size " + std::to_string(c.block_size) + ")");
    expected = expected_tensors(model.config);
  }

  try {
    auto j = nlohmann::json::parse(metadata_field(file, "conditioning"));
    model.conditioning = j.get<std::map<std::string, std::vector<std::string>>>();
  } catch (const nlohmann::json::exception& e) {
    throw Error(path +
                ": metadata 'conditioning' is not a JSON map of lists of names: " + e.what());
  }
  if (model.conditioning != model.tokenizer.conditions)
    throw Error(path + ": metadata 'conditioning' differs from the tokenizer spec's conditions");
  model.conditioning_labels = read_condition_labels(file.metadata, model.conditioning, path);
  model.recommended_guidance = recommended_guidance(file, model);

  model.provenance_json = metadata_field(file, "provenance");
  try {
    if (!nlohmann::json::parse(model.provenance_json).is_object())
      throw Error(path + ": metadata 'provenance' is not a JSON object");
  } catch (const nlohmann::json::exception& e) {
    throw Error(path + ": metadata 'provenance' is not valid JSON: " + e.what());
  }

  std::set<std::string> expected_names;
  for (const auto& want : expected) {
    expected_names.insert(want.name);
    const TensorEntry* t = file.find(want.name);
    if (!t) throw Error(path + ": missing tensor '" + want.name + "'");
    if (t->shape != want.shape)
      throw Error(path + ": tensor '" + want.name + "' has shape " + shape_text(t->shape) +
                  ", the model config needs " + shape_text(want.shape));
    model.tensors[want.name] = read_tensor_as_float(file, *t);
  }
  for (const auto& t : file.tensors)
    if (!expected_names.count(t.name))
      throw Error(path + ": unexpected tensor '" + t.name + "' for this model config");
  return model;
}

}  // namespace dancelm
