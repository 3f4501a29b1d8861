// A loaded dance model: the tokenizer of its file, the native transformer, and the file's
// metadata (config, conditioning vocabulary, provenance).
#pragma once
#include <memory>
#include <string>

#include "model_file.h"
#include "tokenizer.h"
#include "transformer.h"

namespace dancelm {

class Model {
 public:
  // Reads and checks the file (model_file.h); throws dancelm::Error naming it.
  // weights: kFp32 (the reference) or kBf16 (an option, see Transformer).
  static std::shared_ptr<const Model> load(
      const std::string& path, kernels::Precision weights = kernels::Precision::kFp32);

  const std::string& path() const { return path_; }
  const Tokenizer& tokenizer() const { return tokenizer_; }
  const Transformer& transformer() const { return transformer_; }
  const ModelConfig& config() const { return transformer_.config(); }
  int format_version() const { return format_version_; }
  const std::string& provenance_json() const { return provenance_json_; }
  // Whole frames that fit in the window after the conditioning prefix.
  int window_frames() const;
  // Everything `dancelm info` shows, as a JSON object.
  std::string info_json() const;

  Model(const std::string& path, ModelFile file,
        kernels::Precision weights = kernels::Precision::kFp32);  // use load()

 private:
  std::string path_;
  int format_version_;
  Tokenizer tokenizer_;
  Transformer transformer_;
  std::string provenance_json_;
  ConditionLabels conditioning_labels_;
};

}  // namespace dancelm
