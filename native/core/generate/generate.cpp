#include "generate/generate.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "base/error.h"
#include "generate/generate_internal.h"
#include "motion/floor.h"
#include "tokens/control_keys.h"
#include "tokens/controlled_channels.h"

namespace dancelm {

namespace {

std::string format_number(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", v);
  return text;
}

Clip at_tokenizer_fps(const Clip& clip, double fps) {
  return std::abs(clip.fps - fps) < 1e-9 ? clip : resample(clip, fps);
}

// The control clip at the tokenizer's fps, checked to cover the prompt and generated range.
Clip control_clip(const Tokenizer& tok, const GenerateRequest& r, int prompt_frames) {
  if (!r.control) throw Error("controlled joints need a control clip with the animator's keys");
  validate_clip(*r.control, "control clip");
  Clip control = at_tokenizer_fps(*r.control, tok.spec().fps);
  const int needed = prompt_frames + r.frames;
  if (control.frames() < needed)
    throw Error("the control clip has " + std::to_string(control.frames()) + " frames at " +
                format_number(tok.spec().fps) + " fps; controlling the generated range needs " +
                std::to_string(needed) + " (prompt " + std::to_string(prompt_frames) +
                " + generated " + std::to_string(r.frames) + ")");
  return control;
}

}  // namespace

Generation generate(const Model& model, const GenerateRequest& r, const ProgressCallback& progress,
                    const std::atomic<bool>* cancel) {
  const Tokenizer& tok = model.tokenizer();
  if (r.frames < 1) throw Error("frames must be at least 1, got " + std::to_string(r.frames));
  check_setting("variations", r.variations);
  r.sampling.validate();
  const int C = tok.channels();

  SamplingPlan plan;
  plan.prefix = tok.prefix(r.conditions);
  plan.unconditioned_prefix = tok.prefix({});
  // The model file's limits (model_file.h) are the setting's.
  static_assert(kGuidanceMin == sampling_defaults::kGuidanceMin &&
                kGuidanceMax == sampling_defaults::kGuidanceMax);
  plan.guidance = r.guidance.value_or(model.recommended_guidance());
  check_setting("guidance", plan.guidance);
  const bool flat = model.architecture() != Architecture::kFrame;
  if (flat && plan.guidance != 1.0)
    throw Error("guidance needs a frame-level model; this one is a flat GPT (guidance must be 1)");
  if (r.beats.any() && !model.has_beat_inputs())
    throw Error(std::string("bpm / beat_frames / frame_bpm: ") +
                (flat ? "a flat GPT takes no beats"
                      : "this model has no beat inputs (model_config 'beat_inputs')"));
  // The unconditioned pass runs only where it differs from the conditioned one.
  plan.guided =
      !flat && plan.guidance != 1.0 && (plan.prefix != plan.unconditioned_prefix || r.beats.any());
  // The contact step: on by default where the model has contact channels (and root channels
  // to solve); elsewhere it has nothing to act on, and a flat GPT refuses it by name.
  if (flat && r.feet_on_floor.value_or(false))
    throw Error(
        "feet_on_floor needs a frame-level model with contact channels; this one is a "
        "flat GPT (feet_on_floor must be off)");
  const bool contact_model = !flat && model.has_contact_channels() && tok.spec().root_channels;
  plan.feet_on_floor = contact_model && r.feet_on_floor.value_or(sampling_defaults::kFeetOnFloor);
  if (r.floor && !std::isfinite(*r.floor)) throw Error("floor must be a finite height in metres");
  double floor = 0.0;  // the floor's world height (the contact step's)
  RootState root;
  if (r.prompt) {
    validate_clip(*r.prompt, "prompt");
    const Clip prompt = at_tokenizer_fps(*r.prompt, tok.spec().fps);
    plan.prompt_frames = prompt.frames();
    if (plan.prompt_frames > 0) {
      plan.prompt_bins = tok.encode_frames(prompt);
      root = tok.start_state(prompt, plan.prompt_frames - 1);  // on the prompt's floor
      if (plan.feet_on_floor && !r.floor) floor = clip_floor(prompt);
    }
  }
  if (r.floor) {
    floor = *r.floor;
    if (tok.spec().height_from_floor()) root.floor = floor;
  }
  r.beats.validate(plan.prompt_frames + r.frames);
  plan.forced.assign(static_cast<size_t>(r.frames) * C, -1);
  FeetOnFloorSetup& feet = plan.feet;
  feet.floor = floor;
  feet.start = root;
  if (plan.feet_on_floor) feet.keyed.assign(static_cast<size_t>(r.frames) * C, std::nan(""));
  Clip control;
  if (!r.control_joints.empty()) {
    control = control_clip(tok, r, plan.prompt_frames);
    const std::vector<int> bins = tok.encode_frames(control);
    std::vector<double> keyed;  // the contact step decodes controlled channels exactly
    if (plan.feet_on_floor) keyed = tok.channel_values(control);
    for (const auto& joint : r.control_joints) {
      if (joint == "root")
        feet.controls.root = true;
      else
        feet.controls.joints[smpl_joint_index(joint)] = true;
      for (int c : controlled_channels(tok, joint)) {
        plan.controlled.push_back(c);
        for (int g = 0; g < r.frames; ++g) {
          const size_t at = static_cast<size_t>(plan.prompt_frames + g) * C + c;
          plan.forced[static_cast<size_t>(g) * C + c] = bins[at];
          if (plan.feet_on_floor) feet.keyed[static_cast<size_t>(g) * C + c] = keyed[at];
        }
      }
    }
    // A controlled root is integrated from the animator's own state (control_keys.h).
    if (feet.controls.root)
      feet.start = tok.start_state(control, std::max(0, plan.prompt_frames - 1));
    std::sort(plan.controlled.begin(), plan.controlled.end());
    plan.controlled.erase(std::unique(plan.controlled.begin(), plan.controlled.end()),
                          plan.controlled.end());
  }

  const SampledFrames sampled = model.architecture() == Architecture::kFrame
                                    ? sample_frames(model, r, plan, progress, cancel)
                                    : sample_gpt(model, r, plan, progress, cancel);
  if (cancel && cancel->load()) throw Cancelled();

  Generation out;
  out.prompt_frames = plan.prompt_frames;
  out.window_slides = sampled.window_slides;
  out.feet_on_floor = plan.feet_on_floor;
  out.contact = sampled.contact;
  for (size_t v = 0; v < sampled.bins.size(); ++v) {
    const std::vector<int>& frames = sampled.bins[v];
    std::vector<int> ids;
    ids.reserve(frames.size() / C * (C + 1));
    for (size_t f = 0; f < frames.size() / C; ++f) {
      ids.insert(ids.end(), frames.begin() + f * C, frames.begin() + (f + 1) * C);
      ids.push_back(tok.sep_id());  // the grammar: SEP closes every frame
    }
    Clip clip;
    if (plan.feet_on_floor) {  // as solved, the controlled channels exact already
      clip = sampled.solved[v];
      if (!r.control_joints.empty())
        apply_control_bones(tok, clip, control, plan.prompt_frames, r.control_joints);
    } else {
      clip = tok.decode(ids, root);
      if (!r.control_joints.empty())
        clip = apply_control_keys(tok, clip, control, plan.prompt_frames, r.control_joints, root);
    }
    out.clips.push_back(std::move(clip));
    out.tokens.push_back(std::move(ids));
  }
  return out;
}

}  // namespace dancelm
