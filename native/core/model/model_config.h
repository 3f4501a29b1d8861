// The transformer's hyperparameters, as stored in a model file's `model_config` metadata
// (JSON: vocab_size, block_size, n_layer, n_head, n_embd), and the tensors they imply.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace dancelm {

struct ModelConfig {
  int vocab_size = 0;
  int block_size = 0;  // context window in tokens
  int n_layer = 0;
  int n_head = 0;
  int n_embd = 0;

  int head_dim() const { return n_embd / n_head; }
  std::string to_json() const;
  // Throws dancelm::Error naming `what` and the field for anything missing or invalid.
  static ModelConfig from_json(const std::string& json_text, const std::string& what);
  void validate(const std::string& what) const;
};

struct ExpectedTensor {
  std::string name;
  std::vector<int64_t> shape;
};

// Every tensor a model of this config stores, with its shape, in file order
// (scripts/dancelm_tools/model.py state_dict names; the output layer is tied to
// transformer.wte.weight).
std::vector<ExpectedTensor> expected_tensors(const ModelConfig& config);

// The tensors of `layers` GPT-2 blocks of width C named prefix + "<i>." (both
// architectures' transformers use them).
std::vector<ExpectedTensor> block_tensors(const std::string& prefix, int layers, int64_t C);
// Number of parameters of those tensors, computed without listing them; saturates at
// INT64_MAX for configs no file could hold (a header that lies).
int64_t parameter_count(const ModelConfig& config);

}  // namespace dancelm
