// The dancelm model file (docs/FORMAT.md, "Model file"): a safetensors file whose
// __metadata__ holds format, format_version, tokenizer (TokenizerSpec JSON), model_config,
// conditioning and provenance, and whose tensors are the network's weights: a flat GPT
// (architecture "gpt", every version-1 file) or a frame-level model (architecture "frame",
// version 2; version 3 adds its frame_conditions, beat_inputs and contact_head, the tokenizer
// spec version 2 and sampling_defaults). read_model_file checks every part and fails with a
// dancelm::Error naming the file and the problem.
#pragma once
#include <map>
#include <string>
#include <vector>

#include "model/frame_config.h"
#include "model/model_config.h"
#include "tokens/condition_labels.h"
#include "tokens/tokenizer.h"

namespace dancelm {

constexpr int kModelFormatVersion = 3;
// Limits of the guidance scale (the sampling setting's; docs/FORMAT.md 5).
constexpr double kGuidanceMin = 0.0;
constexpr double kGuidanceMax = 10.0;

enum class Architecture { kGpt, kFrame };
const char* architecture_name(Architecture a);
extern const char* const kModelFormatName;  // "dancelm-model"

struct ModelFile {
  std::string path;
  int format_version = 0;
  Architecture architecture = Architecture::kGpt;
  ModelConfig config;        // architecture gpt
  FrameConfig frame_config;  // architecture frame
  TokenizerSpec tokenizer;
  std::string tokenizer_json;  // as stored
  std::map<std::string, std::vector<std::string>> conditioning;
  ConditionLabels conditioning_labels;                // optional metadata key (condition_labels.h)
  std::string provenance_json;                        // a JSON object, as stored
  double recommended_guidance = 1.0;                  // sampling_defaults.guidance (1 when absent)
  std::map<std::string, std::vector<float>> tensors;  // name -> float32 data
};

// Reads the whole file. Checks: safetensors structure (safetensors.h), format name and
// version (a newer version is refused), tokenizer spec, model_config and its architecture,
// vocab_size (and for frame models channels, bins, prefix) equal to the tokenizer's,
// conditioning equal to the tokenizer's, every expected tensor present with its shape and a
// float dtype, and no unexpected tensors.
ModelFile read_model_file(const std::string& path);

}  // namespace dancelm
