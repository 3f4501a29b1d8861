// The contact step inside generation (feet_on_floor.h): a tiny random frame model with contact
// channels generates, and the written motion keeps its planted feet where they landed, its
// tokens are the written motion's, controlled joints come back exactly, and with the step
// off nothing changes.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>

#include "error_of.h"
#include "generate/feet_on_floor.h"
#include "generate/generate.h"
#include "model/model.h"
#include "motion/floor.h"
#include "motion/skeleton.h"

namespace dancelm {
namespace {

constexpr int kBins = 32;

// The default spec with contact channels and floor-relative heights, its ranges narrowed to
// what a body does in a frame, so that random bins are plausible poses.
TokenizerSpec contact_spec(bool contact_channels = true) {
  TokenizerSpec spec = TokenizerSpec::default_spec(kRootHeightFloor, contact_channels);
  spec.bins = kBins;
  for (auto& c : spec.channels) {
    if (c.name.rfind("contact.", 0) == 0) continue;
    if (c.name == "root.height")
      c.lo = 0.80, c.hi = 0.95;
    else if (c.name.rfind("root.", 0) == 0)
      c.lo = -0.04, c.hi = 0.04;
    else
      c.lo = -0.4, c.hi = 0.4;
  }
  return spec;
}

// With `broken`, every weight is NaN (a diverged checkpoint's).
std::shared_ptr<const Model> frame_model(const TokenizerSpec& spec, uint64_t seed,
                                         bool broken = false) {
  ModelFile file;
  file.path = "tiny-contact-model";
  file.format_version = kModelFormatVersion;
  file.architecture = Architecture::kFrame;
  file.tokenizer = spec;
  const Tokenizer tok(spec);
  FrameConfig& c = file.frame_config;
  c.vocab_size = tok.vocab_size();
  c.channels = tok.channels();
  c.bins = tok.bins();
  c.prefix = tok.prefix_length();
  c.block_frames = 24;  // long dances slide the window
  c.n_layer = 1;
  c.n_head = 2;
  c.n_embd = 16;
  c.bin_embd = 4;
  c.dec_layer = 1;
  c.dec_head = 2;
  c.dec_embd = 8;
  c.mixtures = 2;
  c.softmax = true;
  c.linear_frames = 2;
  c.contact_head = spec.contact_channels;
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> normal(0.0f, 0.5f);
  for (const auto& t : expected_tensors(c)) {
    size_t n = 1;
    for (int64_t d : t.shape) n *= static_cast<size_t>(d);
    std::vector<float> w(n);
    for (float& x : w) x = broken ? std::nanf("") : normal(rng);
    file.tensors[t.name] = std::move(w);
  }
  return std::make_shared<const Model>(file.path, std::move(file));
}

// A dancer standing still on a raised floor (the pelvis 1.3 m up), slightly bent.
Clip standing_prompt(int frames) {
  Clip clip = Clip::at_rest(frames, 30.0);
  for (int t = 0; t < frames; ++t) {
    clip.trans[t] = Vec3(0.2, 1.3, -0.1);
    clip.rotation(t, smpl_joint_index("left_knee")) = Vec3(0.1, 0.0, 0.0);
    clip.rotation(t, smpl_joint_index("right_knee")) = Vec3(0.1, 0.0, 0.0);
  }
  return clip;
}

GenerateRequest request(int frames, std::optional<bool> feet) {
  GenerateRequest r;
  r.frames = frames;
  r.prompt = standing_prompt(20);
  r.variations = 2;
  r.seed = 7;
  r.feet_on_floor = feet;
  r.threads = 1;
  return r;
}

Vec3 joint_at(const Clip& clip, int t, int joint) { return clip_joint_positions(clip, t)[joint]; }
Vec3 ankle_at(const Clip& clip, int t, int foot) {
  return joint_at(clip, t, foot_joints()[foot].ankle);
}
double horizontal(const Vec3& v) { return std::hypot(v.x(), v.z()); }

const int kBlend = ContactStepSettings().blend_frames;

// Checks, over every anchored stretch of a generation, that the anchor's ankle does not move
// sideways, and once its landing is blended in not at all, at the height that put its low
// point on `floor` when it landed. Returns {frames held, frames landed} checked.
std::array<int, 2> check_anchors(const Generation& g, double floor) {
  std::array<int, 2> checked = {0, 0};
  for (size_t v = 0; v < g.clips.size(); ++v) {
    const Clip& clip = g.clips[v];
    const std::vector<ContactReport>& reports = g.contact[v];
    EXPECT_EQ(static_cast<int>(reports.size()), clip.frames());
    std::array<int, kFeet> anchored_for = {0, 0};  // frames anchored since it landed
    std::array<double, kFeet> ankle_over_low = {0, 0};
    for (int t = 0; t < clip.frames(); ++t) {
      const int a = reports[t].anchor;
      for (int f = 0; f < kFeet; ++f) {
        const bool landed = reports[t].planted[f] && (t == 0 || !reports[t - 1].planted[f]);
        if (landed) {
          const std::vector<Vec3> joints = clip_joint_positions(clip, t);
          ankle_over_low[f] = joints[foot_joints()[f].ankle].y() - foot_low_point(joints, f);
        }
        const bool anchored = a == f && (landed || anchored_for[f] > 0);
        anchored_for[f] = anchored ? anchored_for[f] + 1 : 0;
      }
      if (a < 0 || t == 0 || reports[t - 1].anchor != a) continue;
      const Vec3 now = ankle_at(clip, t, a), before = ankle_at(clip, t - 1, a);
      EXPECT_LT(horizontal(now - before), 1e-6) << "variation " << v << " frame " << t;
      ++checked[0];
      if (anchored_for[a] > kBlend + 1) {
        EXPECT_LT((now - before).norm(), 1e-6) << "variation " << v << " frame " << t;
        EXPECT_NEAR(now.y() - floor, ankle_over_low[a], 1e-6) << "frame " << t;
        EXPECT_LT(reports[t].error[a], 1e-6);
        ++checked[1];
      }
    }
  }
  return checked;
}

TEST(FeetOnFloor, TheAnchorFootStaysWhereItLandedOnTheFloor) {
  const auto model = frame_model(contact_spec(), 1);
  const Generation g = generate(*model, request(160, std::nullopt));
  ASSERT_TRUE(g.feet_on_floor);  // on by default for a model with contact channels
  const double floor = clip_floor(standing_prompt(20));
  ASSERT_GT(floor, 0.3);  // the raised floor, not the world's origin
  const std::array<int, 2> checked = check_anchors(g, floor);
  EXPECT_GT(checked[0], 40);  // the random model plants its feet often enough to test
  EXPECT_GT(checked[1], 10);
}

TEST(FeetOnFloor, WithoutTheStepThePlantedFeetSlide) {
  const auto model = frame_model(contact_spec(), 1);
  const Generation g = generate(*model, request(160, false));
  EXPECT_FALSE(g.feet_on_floor);
  EXPECT_TRUE(g.contact.empty());
  const Tokenizer& tok = model->tokenizer();
  double slide = 0.0;
  for (size_t v = 0; v < g.clips.size(); ++v) {
    const std::vector<int> contact = tok.decode_contacts(g.tokens[v]);
    for (int t = 1; t < g.clips[v].frames(); ++t)
      for (int f = 0; f < kFeet; ++f)
        if (contact[t * 2 + f] && contact[(t - 1) * 2 + f])
          slide = std::max(slide,
                           horizontal(ankle_at(g.clips[v], t, f) - ankle_at(g.clips[v], t - 1, f)));
  }
  EXPECT_GT(slide, 0.01);
}

// The tokens the model saw are those of the written motion: each frame's root step (in the
// heading the tokens integrate to), height, pelvis tilt and joints, written, bin to the
// frame's tokens.
TEST(FeetOnFloor, TheTokensAreThoseOfTheWrittenMotion) {
  const auto model = frame_model(contact_spec(), 2);
  const GenerateRequest r = request(60, true);
  const Generation g = generate(*model, r);
  const Tokenizer& tok = model->tokenizer();
  const RootState start = tok.start_state(*r.prompt, r.prompt->frames() - 1);
  const int C = tok.channels(), r0 = tok.spec().root_channel_offset();
  const int j0 = tok.spec().joint_channel_offset();
  const std::vector<int>& kept = tok.kept_joints();
  int changed = 0;
  for (size_t v = 0; v < g.clips.size(); ++v) {
    const Clip folded = fold_joints(g.clips[v], kept);
    const std::vector<int> bins = tok.frame_bins(g.tokens[v]);
    double heading = start.heading;
    Vec3 position(start.x, 0.0, start.z);
    for (int t = 0; t < folded.frames(); ++t) {
      const int* b = &bins[static_cast<size_t>(t) * C];
      const Vec3 step = rotation_about_y(-heading) * (folded.trans[t] - position);
      heading = wrap_angle(heading + tok.bin_centre(r0, b[r0]));
      position = folded.trans[t];
      EXPECT_EQ(tok.bin_of(r0 + 1, step.z()), b[r0 + 1]) << "forward, frame " << t;
      EXPECT_EQ(tok.bin_of(r0 + 2, step.x()), b[r0 + 2]) << "sideways, frame " << t;
      EXPECT_EQ(tok.bin_of(r0 + 3, folded.trans[t].y() - start.floor), b[r0 + 3]) << t;
      const Vec3 tilt = matrix_to_axis_angle(rotation_about_y(-heading) *
                                             axis_angle_to_matrix(folded.rotation(t, 0)));
      for (size_t i = 0; i < kept.size(); ++i)
        for (int a = 0; a < 3; ++a) {
          const int c = j0 + 3 * static_cast<int>(i) + a;
          const double value = i == 0 ? tilt[a] : folded.rotation(t, kept[i])[a];
          EXPECT_EQ(tok.bin_of(c, value), b[c]) << "frame " << t << " channel " << c;
        }
    }
    // The step did move the root: the written root is not the bin centres' decode.
    const Clip centres = tok.decode(g.tokens[v], start);
    for (int t = 0; t < folded.frames(); ++t)
      if ((centres.trans[t] - g.clips[v].trans[t]).norm() > 1e-4) ++changed;
  }
  EXPECT_GT(changed, 0);
}

TEST(FeetOnFloor, TheSecondFootsReportedErrorBoundsHowFarItMoves) {
  const auto model = frame_model(contact_spec(), 3);
  const Generation g = generate(*model, request(160, std::nullopt));
  int checked = 0;
  for (size_t v = 0; v < g.clips.size(); ++v) {
    const std::vector<ContactReport>& reports = g.contact[v];
    std::array<int, kFeet> since = {0, 0};
    for (int t = 1; t < g.clips[v].frames(); ++t)
      for (int f = 0; f < kFeet; ++f) {
        since[f] = reports[t].planted[f] ? since[f] + 1 : 0;
        if (since[f] < 2 || reports[t].anchor == f || reports[t - 1].anchor == f) continue;
        // Both frames hold the foot to the same plant (a landing's blend moves it only up and
        // down): sideways it moved at most their two errors.
        const double moved =
            horizontal(ankle_at(g.clips[v], t, f) - ankle_at(g.clips[v], t - 1, f));
        EXPECT_LE(moved, reports[t].error[f] + reports[t - 1].error[f] + 1e-9);
        EXPECT_TRUE(std::isfinite(reports[t].error[f]));
        ++checked;
      }
    const ContactSummary s = summarize_contact(reports);
    double max_error = 0.0;
    for (const auto& r : reports)
      for (int f = 0; f < kFeet; ++f)
        if (r.planted[f] && r.anchor != f) max_error = std::max(max_error, r.error[f]);
    EXPECT_EQ(s.max_error, max_error);
  }
  EXPECT_GT(checked, 5);
}

TEST(FeetOnFloor, SameSeedSameDanceOnAnyThreadCount) {
  const auto model = frame_model(contact_spec(), 4);
  GenerateRequest r = request(50, true);
  r.variations = 3;
  const Generation a = generate(*model, r);
  r.threads = 2;
  const Generation b = generate(*model, r);
  ASSERT_EQ(a.tokens, b.tokens);
  for (size_t v = 0; v < a.clips.size(); ++v) {
    EXPECT_EQ(a.clips[v].trans, b.clips[v].trans);
    EXPECT_EQ(a.clips[v].rotations, b.clips[v].rotations);
  }
  r.seed = 8;
  EXPECT_NE(generate(*model, r).tokens, a.tokens);
}

// A control clip: the prompt then a left leg that kicks, the root walking forward.
Clip control_clip(int frames) {
  Clip c = standing_prompt(frames);
  for (int t = 0; t < frames; ++t) {
    const double s = t / 30.0;
    c.trans[t] = Vec3(0.2 + 0.3 * s, 1.3 + 0.02 * std::sin(6.0 * s), -0.1 + 0.1 * s);
    c.rotation(t, smpl_joint_index("left_hip")) = Vec3(-0.3 * std::sin(4.0 * s), 0.05, 0.0);
    c.rotation(t, smpl_joint_index("left_knee")) = Vec3(0.2 + 0.2 * std::sin(3.0 * s), 0, 0);
    c.rotation(t, smpl_joint_index("spine3")) = Vec3(0.0, 0.1 * s, 0.0);
  }
  return c;
}

TEST(FeetOnFloor, ControlledJointsComeBackExactlyAndTheirLegGetsNoIk) {
  const auto model = frame_model(contact_spec(), 5);
  GenerateRequest r = request(80, true);
  r.control = control_clip(100);
  r.control_joints = {"left_hip", "left_knee", "spine3"};
  const Generation g = generate(*model, r);
  const int left = 0;
  for (size_t v = 0; v < g.clips.size(); ++v)
    for (int t = 0; t < g.clips[v].frames(); ++t) {
      for (const char* j : {"left_hip", "left_knee", "spine3"})
        EXPECT_EQ(g.clips[v].rotation(t, smpl_joint_index(j)),
                  r.control->rotation(20 + t, smpl_joint_index(j)))
            << j << " frame " << t;
      // The left leg is the animator's: held by nothing but the root, its error is whatever
      // is left (reported); the right leg is held by IK.
      EXPECT_TRUE(std::isfinite(g.contact[v][t].error[left]));
    }
}

TEST(FeetOnFloor, AControlledRootIsTheAnimatorsAndThePlantedFeetAreHeldByIk) {
  const auto model = frame_model(contact_spec(), 6);
  GenerateRequest r = request(80, true);
  r.control = control_clip(100);
  r.control_joints = {"root"};
  const Generation g = generate(*model, r);
  int held = 0;
  for (size_t v = 0; v < g.clips.size(); ++v)
    for (int t = 0; t < g.clips[v].frames(); ++t) {
      EXPECT_LT((g.clips[v].trans[t] - r.control->trans[20 + t]).norm(), 1e-9) << "frame " << t;
      EXPECT_EQ(g.contact[v][t].anchor, -1);
      for (int f = 0; f < kFeet; ++f) held += g.contact[v][t].planted[f];
    }
  EXPECT_GT(held, 10);
  // Off, the root is the animator's too: the same keys, the same root.
  r.feet_on_floor = false;
  const Generation off = generate(*model, r);
  for (int t = 0; t < off.clips[0].frames(); ++t)
    EXPECT_LT((off.clips[0].trans[t] - r.control->trans[20 + t]).norm(), 1e-9) << "frame " << t;
}

TEST(FeetOnFloor, OffIsTheSampledTokensDecodedAsBefore) {
  const auto model = frame_model(contact_spec(), 7);
  const GenerateRequest r = request(40, false);
  const Generation g = generate(*model, r);
  const Tokenizer& tok = model->tokenizer();
  const RootState start = tok.start_state(*r.prompt, r.prompt->frames() - 1);
  for (size_t v = 0; v < g.clips.size(); ++v) {
    const Clip decoded = tok.decode(g.tokens[v], start);
    EXPECT_EQ(decoded.trans, g.clips[v].trans);
    EXPECT_EQ(decoded.rotations, g.clips[v].rotations);
  }
  // A model without contact channels: the default is the step off, token for token.
  const auto plain = frame_model(contact_spec(false), 7);
  EXPECT_EQ(generate(*plain, request(40, std::nullopt)).tokens,
            generate(*plain, request(40, false)).tokens);
  EXPECT_FALSE(generate(*plain, request(10, std::nullopt)).feet_on_floor);
}

TEST(FeetOnFloor, AModelWithoutContactChannelsIgnoresItAndAFlatGptRefusesIt) {
  // A frame model without contact channels has nothing to plant: on changes nothing.
  const auto plain = frame_model(contact_spec(false), 8);
  const Generation on = generate(*plain, request(20, true));
  EXPECT_FALSE(on.feet_on_floor);
  EXPECT_EQ(on.tokens, generate(*plain, request(20, false)).tokens);

  ModelFile file;
  file.path = "tiny-gpt";
  file.format_version = 1;
  file.architecture = Architecture::kGpt;
  file.tokenizer = TokenizerSpec::default_spec();
  file.tokenizer.bins = kBins;
  const Tokenizer tok(file.tokenizer);
  file.config = {tok.vocab_size(), 3 * tok.tokens_per_frame() + tok.prefix_length(), 1, 1, 8};
  std::mt19937_64 rng(9);
  std::normal_distribution<float> normal(0.0f, 0.1f);
  for (const auto& t : expected_tensors(file.config)) {
    size_t n = 1;
    for (int64_t d : t.shape) n *= static_cast<size_t>(d);
    std::vector<float> w(n);
    for (float& x : w) x = normal(rng);
    file.tensors[t.name] = std::move(w);
  }
  const Model gpt(file.path, std::move(file));
  GenerateRequest r;
  r.frames = 2;
  r.feet_on_floor = true;
  EXPECT_NE(error_of([&] { generate(gpt, r); }).find("feet_on_floor needs a frame-level model"),
            std::string::npos);
  r.feet_on_floor = false;
  EXPECT_EQ(generate(gpt, r).clips.size(), 1u);
}

TEST(FeetOnFloor, AGivenFloorIsWhereTheFeetLand) {
  const auto model = frame_model(contact_spec(), 1);
  GenerateRequest r = request(100, true);
  r.floor = -0.25;
  const Generation g = generate(*model, r);
  EXPECT_GT(check_anchors(g, -0.25)[1], 10);
  r.floor = std::nan("");
  EXPECT_NE(error_of([&] { generate(*model, r); }).find("floor"), std::string::npos);
}

TEST(FeetOnFloor, ANetworkOfNanIsAClearErrorNotACrash) {
  // No bin of a channel is finite: refused after the sampling loop (found by fuzz_generate,
  // where the draw read before its empty candidate list).
  const auto model = frame_model(contact_spec(), 1, true);
  for (const bool feet : {true, false}) {
    const std::string e = error_of([&] { generate(*model, request(4, feet)); });
    EXPECT_NE(e.find("no finite probability for channel"), std::string::npos) << e;
    EXPECT_NE(e.find("at generated frame 0"), std::string::npos) << e;
  }
}

}  // namespace
}  // namespace dancelm
