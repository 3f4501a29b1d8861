// libFuzzer harness: the native generate() entry point over random settings and random tiny
// models. Every run must end in one of three ways: a Generation that holds what was asked
// (one clip per variation, every frame finite), a dancelm::Error (a documented refusal), or
// Cancelled when the harness cancelled it; anything else (a crash, another exception, UB
// under the sanitizers, a hang past -timeout) is a finding. A run is also repeated with
// another thread count, and must give the same tokens bit for bit.
//
// Input: FuzzedDataProvider bytes, read in this order:
//   the tokenizer spec (bins, kept joints, root channels, conditioning values), the frame
//   model's config (tiny: 1-2 layers, 2-16 wide, a window of 2-24 frames, mixture and/or
//   softmax head, 0-3 linear frames) and a weight scale (1e-3 .. 1e3, sometimes huge) with a
//   weight seed; then the request: frames (1-40), variations (1-8, sometimes 0 or 65), a
//   prompt of 0-30 frames (none, or fps other than the model's), controlled joints (any
//   subset of the kept ones and root, sometimes an unknown name) and their control clip
//   (sometimes too short), conditions (known values, unknown values, unknown groups),
//   seed, temperature (0, tiny, 1, large, negative, NaN), top-k (-1 .. bins + 2), top-p
//   (0, tiny, 0.5, 1, above 1, NaN), keep_frames, threads (0-3), and a frame at which to
//   cancel (or none).
// Seeds: tests/fuzz/seeds/fuzz_generate/ (committed, made by make_seeds.py).
#include <fuzzer/FuzzedDataProvider.h>

#include <atomic>
#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "fuzz_support.h"
#include "generate/generate.h"
#include "model/model.h"
#include "motion/skeleton.h"

using namespace dancelm;

namespace {

// Joints a spec may keep, in SMPL order (a spec's joints must be); the pelvis is always kept.
const char* const kJointPool[] = {"left_hip",   "right_hip",  "left_knee",     "right_knee",
                                  "spine3",     "neck",       "left_shoulder", "right_shoulder",
                                  "left_elbow", "right_elbow"};

double pick_double(FuzzedDataProvider& in, std::initializer_list<double> choices) {
  const std::vector<double> v(choices);
  return v[in.ConsumeIntegralInRange<size_t>(0, v.size() - 1)];
}

TokenizerSpec random_spec(FuzzedDataProvider& in) {
  TokenizerSpec spec = TokenizerSpec::default_spec();
  spec.bins = in.ConsumeIntegralInRange(2, 24);
  spec.root_channels = in.ConsumeBool();
  spec.joints.assign(1, "pelvis");
  for (const char* j : kJointPool)
    if (in.ConsumeIntegralInRange(0, 3) == 0) spec.joints.push_back(j);
  spec.channels.clear();
  for (const auto& name : TokenizerSpec::channel_names(spec.joints, spec.root_channels)) {
    const double half = pick_double(in, {0.05, 0.5, 3.14159, 100.0});
    spec.channels.push_back({name, -half, half});
  }
  spec.conditions["genre"] = {"none"};
  if (in.ConsumeBool()) spec.conditions["genre"].push_back("salsa");
  if (in.ConsumeBool()) spec.conditions["dancer"].push_back("alice");
  return spec;
}

std::shared_ptr<const Model> random_model(FuzzedDataProvider& in) {
  ModelFile file;
  file.path = "fuzz-model";
  file.format_version = kModelFormatVersion;
  file.architecture = Architecture::kFrame;
  file.tokenizer = random_spec(in);
  const Tokenizer tok(file.tokenizer);
  FrameConfig& c = file.frame_config;
  c.vocab_size = tok.vocab_size();
  c.channels = tok.channels();
  c.bins = tok.bins();
  c.prefix = tok.prefix_length();
  c.block_frames = in.ConsumeIntegralInRange(2, 24);
  c.n_layer = in.ConsumeIntegralInRange(1, 2);
  c.n_head = in.ConsumeIntegralInRange(1, 2);
  c.n_embd = c.n_head * in.ConsumeIntegralInRange(1, 8);
  c.bin_embd = in.ConsumeIntegralInRange(1, 4);
  c.dec_layer = 1;
  c.dec_head = in.ConsumeIntegralInRange(1, 2);
  c.dec_embd = c.dec_head * in.ConsumeIntegralInRange(1, 4);
  c.mixtures = in.ConsumeIntegralInRange(0, 3);
  c.softmax = c.mixtures == 0 || in.ConsumeBool();
  c.linear_frames = in.ConsumeIntegralInRange(0, 3);
  const double scale = pick_double(in, {1e-3, 0.1, 0.5, 1.0, 3.0, 1e3, 1e30});
  std::mt19937_64 rng(in.ConsumeIntegral<uint64_t>());
  std::normal_distribution<float> normal(0.0f, 1.0f);
  for (const auto& t : expected_tensors(c)) {
    size_t n = 1;
    for (int64_t d : t.shape) n *= static_cast<size_t>(d);
    std::vector<float> w(n);
    for (float& x : w) x = static_cast<float>(normal(rng) * scale);
    file.tensors[t.name] = std::move(w);
  }
  return std::make_shared<const Model>("fuzz-model", std::move(file));
}

Clip random_clip(FuzzedDataProvider& in, int frames, double fps) {
  Clip clip = Clip::at_rest(frames, fps);
  std::mt19937_64 rng(in.ConsumeIntegral<uint32_t>());
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (auto& r : clip.rotations) r = Vec3(u(rng), u(rng), u(rng)) * 1.5;
  for (int f = 0; f < frames; ++f) clip.trans[f] = Vec3(f * 0.02 * u(rng), 0.9 + 0.1 * u(rng), 0);
  return clip;
}

GenerateRequest random_request(FuzzedDataProvider& in, const Tokenizer& tok) {
  GenerateRequest r;
  r.frames = in.ConsumeIntegralInRange(0, 40);
  r.variations = in.ConsumeIntegralInRange(0, 20) == 0 ? (in.ConsumeBool() ? 0 : 65)
                                                       : in.ConsumeIntegralInRange(1, 8);
  const double fps = in.ConsumeIntegralInRange(0, 5) == 0 ? 24.0 : tok.spec().fps;
  const int prompt_frames = in.ConsumeIntegralInRange(-1, 30);
  if (prompt_frames >= 0) r.prompt = random_clip(in, prompt_frames, fps);
  for (const auto& j : tok.spec().joints)
    if (in.ConsumeIntegralInRange(0, 3) == 0) r.control_joints.push_back(j);
  if (in.ConsumeIntegralInRange(0, 3) == 0) r.control_joints.push_back("root");
  if (in.ConsumeIntegralInRange(0, 15) == 0) r.control_joints.push_back("left_wing");
  if (!r.control_joints.empty() || in.ConsumeBool()) {
    const int need = std::max(prompt_frames, 0) + r.frames;
    const int have = in.ConsumeIntegralInRange(0, 7) == 0 ? need / 2 : need + 3;
    r.control = random_clip(in, std::max(have, 0), fps);
  }
  switch (in.ConsumeIntegralInRange(0, 5)) {
    case 0:
      r.conditions["genre"] = "salsa";
      break;
    case 1:
      r.conditions["genre"] = "polka";
      break;  // unknown value
    case 2:
      r.conditions["weather"] = "rain";
      break;  // unknown group
    case 3:
      r.conditions["dancer"] = "alice";
      break;
    default:
      break;
  }
  r.seed = in.ConsumeIntegral<uint64_t>();
  r.sampling.temperature = pick_double(in, {0.0, 1e-30, 0.3, 1.0, 2.5, 1e30, -1.0, NAN, INFINITY});
  r.sampling.top_k = in.ConsumeIntegralInRange(-1, tok.bins() + 2);
  r.sampling.top_p = pick_double(in, {1.0, 0.5, 1e-9, 0.999999, 0.0, 1.0000001, NAN});
  r.keep_frames = in.ConsumeIntegralInRange(-1, 30);
  r.threads = in.ConsumeIntegralInRange(0, 3);
  return r;
}

void check_generation(const Generation& g, const GenerateRequest& r) {
  if (static_cast<int>(g.clips.size()) != r.variations) fuzz::finding("one clip per variation");
  for (const Clip& clip : g.clips) {
    if (clip.frames() != r.frames) fuzz::finding("a clip of the asked frames");
    for (const Vec3& v : clip.trans)
      if (!v.allFinite()) fuzz::finding("NaN or infinity in written translation");
    for (const Vec3& v : clip.rotations)
      if (!v.allFinite()) fuzz::finding("NaN or infinity in written rotation");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  FuzzedDataProvider in(data, size);
  std::shared_ptr<const Model> model;
  try {
    model = random_model(in);
  } catch (const Error& e) {
    // The drawn spec and config are valid by construction: only the model's own checks
    // (naming it) may refuse them.
    fuzz::expect_message_starts_with(e, "fuzz-model");
    return 0;
  }
  GenerateRequest r = random_request(in, model->tokenizer());
  const int cancel_at = in.ConsumeIntegralInRange(-1, 40);  // -1: never
  std::atomic<bool> cancel{false};
  auto progress = [&](int done, int) {
    if (done == cancel_at) cancel.store(true);
  };
  Generation g;
  try {
    g = generate(*model, r, progress, &cancel);
  } catch (const Cancelled&) {
    if (cancel_at < 0) fuzz::finding("cancelled without a cancel");
    return 0;
  } catch (const Error&) {
    return 0;  // a documented refusal
  }
  if (cancel_at >= 1 && cancel_at <= r.frames) fuzz::finding("finished after a cancel");
  check_generation(g, r);
  // The same request on another thread count: the same tokens, bit for bit.
  if (in.ConsumeBool()) {
    GenerateRequest again = r;
    again.threads = r.threads == 1 ? 2 : 1;
    std::atomic<bool> never{false};
    const Generation h = generate(*model, again, nullptr, &never);
    if (h.tokens != g.tokens) fuzz::finding("tokens depend on the thread count");
  }
  return 0;
}
