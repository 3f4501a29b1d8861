// A loaded dance model: the tokenizer of its file, the native network (a flat GPT or a
// frame-level model, as the file's architecture says), and the file's metadata (config,
// conditioning vocabulary, provenance).
#pragma once
#include <memory>
#include <string>

#include "model/frame_model.h"
#include "model/model_file.h"
#include "model/transformer.h"
#include "tokens/tokenizer.h"

namespace dancelm {

class Model {
 public:
  // Reads and checks the file (model_file.h); throws dancelm::Error naming it.
  // weights: kFp32 (the reference) or kBf16 (an option, see Transformer).
  static std::shared_ptr<const Model> load(const std::string& path,
                                           kernels::Precision weights = kernels::Precision::kFp32);

  const std::string& path() const { return path_; }
  const Tokenizer& tokenizer() const { return tokenizer_; }
  Architecture architecture() const { return architecture_; }
  // The network; each throws dancelm::Error when the model has the other architecture.
  const Transformer& transformer() const;
  const FrameModel& frame_model() const;
  int format_version() const { return format_version_; }
  // sampling_defaults.guidance of the file (1 when absent): generation's default guidance.
  double recommended_guidance() const { return recommended_guidance_; }
  // What the frame-level model takes beyond the motion (false for a flat GPT).
  bool has_beat_inputs() const;
  bool has_contact_channels() const { return tokenizer_.spec().contact_channels; }
  const std::string& provenance_json() const { return provenance_json_; }
  const ConditionLabels& conditioning_labels() const { return conditioning_labels_; }
  int64_t parameter_count() const;
  int64_t weight_bytes() const { return parameter_count() * 4; }  // as fp32
  int64_t step_weight_bytes() const;
  kernels::Precision weight_precision() const { return weights_; }
  int vocab_size() const { return tokenizer_.vocab_size(); }
  // Whole frames that fit in the window after the conditioning prefix.
  int window_frames() const;
  // Everything `dancelm info` shows, as a JSON object.
  std::string info_json() const;

  Model(const std::string& path, ModelFile file,
        kernels::Precision weights = kernels::Precision::kFp32);  // use load()

 private:
  std::string path_;
  int format_version_;
  double recommended_guidance_;
  Architecture architecture_;
  Tokenizer tokenizer_;
  std::unique_ptr<Transformer> transformer_;
  std::unique_ptr<FrameModel> frame_model_;
  kernels::Precision weights_;
  std::string config_json_;
  std::string provenance_json_;
  ConditionLabels conditioning_labels_;
};

}  // namespace dancelm
