// Internal to generation (generate.cpp and one sampling loop per architecture): what every
// architecture gets, and what its loop returns.
#pragma once
#include <atomic>
#include <vector>

#include "generate/feet_on_floor.h"
#include "generate/generate.h"

namespace dancelm {

struct SamplingPlan {
  std::vector<int> prefix;       // BOS + conditions
  std::vector<int> prompt_bins;  // prompt_frames x channels
  int prompt_frames = 0;
  // forced[g * channels + c]: the bin of channel c in generated frame g, or -1 to sample.
  std::vector<int> forced;
  std::vector<int> controlled;  // channels forced over the whole range, sorted
  // Guidance (frame models): the scale, and whether the unconditioned pass runs (a scale
  // other than 1 and inputs that differ from the unconditioned ones).
  double guidance = 1.0;
  bool guided = false;
  std::vector<int> unconditioned_prefix;  // BOS + every condition none
  // The contact step after every sampled frame (frame models with contact channels).
  bool feet_on_floor = false;
  FeetOnFloorSetup feet;
};

struct SampledFrames {
  std::vector<std::vector<int>> bins;  // per variation: frames x channels
  int window_slides = 0;
  // With feet_on_floor, per variation: the frames as solved, and the contact step's reports.
  std::vector<Clip> solved;
  std::vector<std::vector<ContactReport>> contact;
};

SampledFrames sample_gpt(const Model& model, const GenerateRequest& request,
                         const SamplingPlan& plan, const ProgressCallback& progress,
                         const std::atomic<bool>* cancel);
SampledFrames sample_frames(const Model& model, const GenerateRequest& request,
                            const SamplingPlan& plan, const ProgressCallback& progress,
                            const std::atomic<bool>* cancel);

}  // namespace dancelm
