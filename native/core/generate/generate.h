// Generating dances with a loaded model: conditioning prefix, optional prompt to continue,
// optional controlled joints whose channels come from the animator's keys, a batch of
// variations decoded together, windows that slide for long dances, progress and
// cancellation.
#pragma once
#include <atomic>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "generate/beat_inputs.h"
#include "generate/cancelled.h"
#include "generate/contact_step.h"
#include "generate/sampler.h"
#include "model/model.h"
#include "motion/clip.h"

namespace dancelm {

struct GenerateRequest {
  int frames = 0;              // frames to generate, at the tokenizer's fps
  Conditions conditions;       // group -> value; a missing group is "none"
  std::optional<Clip> prompt;  // the dance to continue (its last frames fill the window)
  // Joints whose channels are forced over the generated range: SMPL names of kept joints,
  // or "root" for the root channels. Their values come from `control`, whose timeline is
  // the prompt's extended by the generated frames: generated frame g takes control frame
  // prompt_frames + g (g without a prompt), at the tokenizer's fps.
  std::vector<std::string> control_joints;
  std::optional<Clip> control;
  uint64_t seed = sampling_defaults::kSeed;
  int variations = sampling_defaults::kVariations;  // 1..kMaxVariations
  SamplingParams sampling;
  // Classifier-free guidance scale (docs/FORMAT.md 5.2; frame models): unset, the model
  // file's recommended value; 1 is none.
  std::optional<double> guidance;
  // The beats to follow (models with beat inputs), on the timeline of `control`.
  BeatRequest beats;
  // The contact step after every sampled frame (docs/TRAINING.md, "The contact step"): on
  // (or unset) acts only where the model has contact channels; a flat GPT refuses true.
  std::optional<bool> feet_on_floor;
  // The floor's world height for the contact step (and, with root_height "floor", for the
  // decoded heights): unset, the prompt's (the one floor rule), or 0 without a prompt.
  std::optional<double> floor;
  int keep_frames = 0;  // whole frames kept when the window slides; 0: default
  int threads = 0;      // OpenMP threads; 0: OMP_NUM_THREADS or all cores
};

struct Generation {
  std::vector<Clip> clips;               // one per variation: the generated frames only
  std::vector<std::vector<int>> tokens;  // one per variation: frames and separators
  int prompt_frames = 0;
  int window_slides = 0;
  // With the contact step: per variation, per generated frame, what it did (the anchor, the
  // feet planted, each planted ankle's distance from its plant: the second foot's IK error).
  bool feet_on_floor = false;
  std::vector<std::vector<ContactReport>> contact;
};

// frames done, frames total; called from the generating thread after every frame, and with
// the frames done so far between the chunks of a long window refill (a prompt, a slide).
using ProgressCallback = std::function<void(int, int)>;

// Throws dancelm::Error for bad requests (unknown condition values list the valid ones,
// unknown or uncontrollable joints, a control clip too short) and Cancelled when `cancel`
// becomes true; checked before every model call.
Generation generate(const Model& model, const GenerateRequest& request,
                    const ProgressCallback& progress = nullptr,
                    const std::atomic<bool>* cancel = nullptr);

}  // namespace dancelm
