#include "model_file.h"

#include <nlohmann/json.hpp>
#include <set>

#include "error.h"
#include "safetensors.h"

namespace dancelm {

const char* const kModelFormatName = "dancelm-model";

namespace {

std::string shape_text(const std::vector<int64_t>& shape) {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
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
  model.config = ModelConfig::from_json(metadata_field(file, "model_config"), path);
  const int vocab = Tokenizer(model.tokenizer).vocab_size();
  if (model.config.vocab_size != vocab)
    throw Error(path + ": model_config vocab_size " + std::to_string(model.config.vocab_size) +
                " differs from the tokenizer's vocabulary of " + std::to_string(vocab));
  // Before expected_tensors() lists what the config implies: a config claiming far more
  // parameters than the file holds (F16/BF16 at least 2 bytes each) allocates nothing.
  const ModelConfig& c = model.config;
  check_claimed_elements(file, static_cast<uint64_t>(parameter_count(c)), 2,
                         "model_config claims " + std::to_string(parameter_count(c)) + " parameters (n_layer " +
                             std::to_string(c.n_layer) + ", n_embd " + std::to_string(c.n_embd) + ", vocab_size " +
                             std::to_string(c.vocab_size) + ", block_size " + std::to_string(c.block_size) + ")");

  try {
    auto j = nlohmann::json::parse(metadata_field(file, "conditioning"));
    model.conditioning = j.get<std::map<std::string, std::vector<std::string>>>();
  } catch (const nlohmann::json::exception& e) {
    throw Error(path + ": metadata 'conditioning' is not a JSON map of lists of names: " +
                e.what());
  }
  if (model.conditioning != model.tokenizer.conditions)
    throw Error(path + ": metadata 'conditioning' differs from the tokenizer spec's conditions");

  model.provenance_json = metadata_field(file, "provenance");
  try {
    if (!nlohmann::json::parse(model.provenance_json).is_object())
      throw Error(path + ": metadata 'provenance' is not a JSON object");
  } catch (const nlohmann::json::exception& e) {
    throw Error(path + ": metadata 'provenance' is not valid JSON: " + e.what());
  }

  std::set<std::string> expected_names;
  for (const auto& want : expected_tensors(model.config)) {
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
