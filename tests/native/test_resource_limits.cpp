// Resource limits of the readers: a BVH that claims (or holds) more frames or poses than
// dancelm reads, and a model header that claims far more parameters than its file holds,
// are refused with an error naming the file and the limit, before anything is allocated
// for the claim. (tests/python/native/test_resource_limits.py runs the same files through the CLI
// under a 1 GB address-space limit, which shows that nothing large is allocated.)
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>

#include "base/error.h"
#include "bvh/bvh_reader.h"
#include "error_of.h"
#include "model/frame_config.h"
#include "model/model_file.h"

namespace dancelm {
namespace {

// A root with `channels` rotation channels and `chain` more joints below it, each without
// channels, then "Frames: <frames>" and `body`.
std::string bvh_text(int chain, bool channels, long frames, const std::string& body) {
  std::string text = "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS " +
                     std::string(channels ? "1 Xrotation" : "0") + "\n";
  for (int j = 0; j < chain; ++j)
    text += "JOINT J" + std::to_string(j) + "\n{\nOFFSET 0 1 0\nCHANNELS 0\n";
  for (int j = 0; j < chain; ++j) text += "}\n";
  text += "}\nMOTION\nFrames: " + std::to_string(frames) + "\nFrame Time: 0.0333333\n" + body;
  return text;
}

TEST(ResourceLimits, BvhClaimingTenMillionFramesIsRefusedByTheFrameLimit) {
  const std::string message =
      error_of([] { parse_bvh(bvh_text(1, true, 10000000, "0\n"), "long.bvh"); });
  EXPECT_NE(message.find("long.bvh:"), std::string::npos) << message;
  EXPECT_NE(message.find("'Frames: 10000000' is more than the 1000000 frames"), std::string::npos)
      << message;
}

TEST(ResourceLimits, BvhWithTooManyPosesIsRefused) {
  // 101 joints x 100,000 frames = 10.1M poses (about 1 GB parsed) > 10M.
  const std::string message =
      error_of([] { parse_bvh(bvh_text(100, true, 100000, "0\n"), "wide.bvh"); });
  EXPECT_NE(message.find("wide.bvh:"), std::string::npos) << message;
  EXPECT_NE(message.find("of 101 joints makes 10100000 poses, more than the 10000000"),
            std::string::npos)
      << message;
}

TEST(ResourceLimits, BvhWithoutChannelsCannotClaimFramesItHasNoLinesFor) {
  // No values to count, so each frame must at least have its line: 500,000 frames from a
  // file that ends after 'Frame Time:' would otherwise allocate 48 MB for nothing.
  const std::string message =
      error_of([] { parse_bvh(bvh_text(0, false, 500000, ""), "static.bvh"); });
  EXPECT_NE(message.find("static.bvh:"), std::string::npos) << message;
  EXPECT_NE(message.find("needs a line per frame"), std::string::npos) << message;
  // A still skeleton with its empty frame lines reads.
  EXPECT_EQ(parse_bvh(bvh_text(0, false, 3, "\n\n\n"), "static.bvh").frames, 3);
}

TEST(ResourceLimits, BvhUnderTheLimitsStillReads) {
  std::string body;
  for (int t = 0; t < 1000; ++t) body += std::to_string(t % 90) + "\n";
  const Bvh bvh = parse_bvh(bvh_text(99, true, 1000, body), "ok.bvh");
  EXPECT_EQ(bvh.frames, 1000);
  EXPECT_EQ(bvh.joints(), 100);
}

// A model file with valid metadata for `config_json` (format version `version`) and a small
// data section without any tensors.
std::string write_header_only_model(const std::string& config_json, const std::string& version,
                                    const std::string& name) {
  const TokenizerSpec spec = TokenizerSpec::default_spec();
  nlohmann::json conditioning = nlohmann::json::parse(spec.to_json())["conditions"];
  const nlohmann::json header = {{"__metadata__",
                                  {{"format", "dancelm-model"},
                                   {"format_version", version},
                                   {"tokenizer", spec.to_json()},
                                   {"model_config", config_json},
                                   {"conditioning", conditioning.dump()},
                                   {"provenance", "{}"}}}};
  const std::string text = header.dump();
  const std::string path =
      testing::TempDir() + "/claims_" + std::to_string(getpid()) + "_" + name + ".safetensors";
  std::ofstream out(path, std::ios::binary);
  uint64_t n = text.size();
  for (int i = 0; i < 8; ++i) out.put(static_cast<char>((n >> (8 * i)) & 0xff));
  out << text;
  out.write(std::string(4096, '\0').data(), 4096);  // a small data section
  return path;
}

std::string write_header_only_model(const ModelConfig& config) {
  return write_header_only_model(config.to_json(), "1", "gpt_" + std::to_string(config.n_layer));
}

ModelConfig config_of(int n_layer, int n_embd) {
  ModelConfig c;
  c.vocab_size = Tokenizer(TokenizerSpec::default_spec()).vocab_size();
  c.block_size = 1024;
  c.n_layer = n_layer;
  c.n_head = 16;
  c.n_embd = n_embd;
  return c;
}

TEST(ResourceLimits, ModelHeaderClaimingATrillionParametersIsRefused) {
  const ModelConfig config = config_of(80000, 1024);  // 12 * 1024^2 * 80000 = 1.0e12
  ASSERT_GT(parameter_count(config), 1000000000000LL);
  const std::string path = write_header_only_model(config);
  const std::string message = error_of([&] { read_model_file(path); });
  std::remove(path.c_str());
  EXPECT_EQ(
      message.rfind(path + ": model_config claims " + std::to_string(parameter_count(config)) +
                        " parameters (n_layer 80000, n_embd 1024",
                    0),
      0u)
      << message;
  EXPECT_NE(message.find("the data section holds only 4096 bytes"), std::string::npos) << message;
}

TEST(ResourceLimits, ParameterCountOfTheLargestConfigDoesNotOverflow) {
  // Every field at its largest (2^24) is 2^24 * 12 * 2^48 parameters: saturated, and the
  // reader refuses it before listing 200 million tensors.
  const ModelConfig config = config_of(1 << 24, 1 << 24);
  EXPECT_EQ(parameter_count(config), std::numeric_limits<int64_t>::max());
  const std::string path = write_header_only_model(config);
  const std::string message = error_of([&] { read_model_file(path); });
  std::remove(path.c_str());
  EXPECT_NE(message.find("model_config claims 9223372036854775807 parameters"), std::string::npos)
      << message;
  // A small config's count is exact: embeddings, 12 C^2 + 13 C per layer, final LayerNorm.
  EXPECT_EQ(parameter_count(config_of(1, 4)),
            config_of(1, 4).vocab_size * 4 + 1024 * 4 + 12 * 16 + 13 * 4 + 8);
}

// A frame-level config that matches the default tokenizer, `layers` temporal layers of width
// `width` and the decoder as given.
FrameConfig frame_config_of(int layers, int width, int dec_layer, int dec_embd) {
  const Tokenizer tokenizer(TokenizerSpec::default_spec());
  FrameConfig c;
  c.vocab_size = tokenizer.vocab_size();
  c.channels = tokenizer.channels();
  c.bins = tokenizer.bins();
  c.prefix = tokenizer.prefix_length();
  c.block_frames = 32;
  c.n_layer = layers;
  c.n_head = 1;
  c.n_embd = width;
  c.bin_embd = 4;
  c.dec_layer = dec_layer;
  c.dec_head = 1;
  c.dec_embd = dec_embd;
  c.mixtures = 2;
  c.linear_frames = 4;
  return c;
}

// Found by review of the frame-level header: a million layers of width 1 is about 26
// million parameters, within validate()'s bound, and a header of a few hundred bytes made
// the reader list 25 million tensor names (gigabytes) before it found none in the file.
TEST(ResourceLimits, FrameHeaderClaimingAMillionLayersIsRefusedBeforeListingThem) {
  const FrameConfig config = frame_config_of(1 << 20, 1, 1 << 20, 1);
  config.validate("test");  // within the architecture's own bound
  const std::string path = write_header_only_model(config.to_json(), "2", "frame_layers");
  const std::string message = error_of([&] { read_model_file(path); });
  std::remove(path.c_str());
  EXPECT_EQ(message.rfind(
                path + ": model_config claims " + std::to_string(parameter_count(config)) +
                    " parameters (architecture frame, n_layer 1048576, n_embd 1, dec_layer 1048576",
                0),
            0u)
      << message;
  EXPECT_NE(message.find("the data section holds only 4096 bytes"), std::string::npos) << message;
}

TEST(ResourceLimits, FrameParameterCountEqualsItsTensorsWithoutListingThem) {
  for (FrameConfig c :
       {frame_config_of(2, 64, 1, 32), frame_config_of(1, 2, 2, 4), frame_config_of(3, 8, 1, 8)}) {
    for (int variant = 0; variant < 3; ++variant) {
      if (variant == 1) c.linear_frames = 0, c.softmax = true;
      if (variant == 2) c.mixtures = 0;
      int64_t listed = 0;
      for (const auto& t : expected_tensors(c)) {
        int64_t k = 1;
        for (auto d : t.shape) k *= d;
        listed += k;
      }
      EXPECT_EQ(parameter_count(c), listed) << c.to_json();
    }
  }
  // Every field at its largest saturates instead of overflowing.
  FrameConfig huge = frame_config_of(1 << 20, 1 << 20, 1 << 20, 1 << 20);
  huge.channels = huge.bins = huge.bin_embd = huge.linear_frames = 1 << 20;
  EXPECT_EQ(parameter_count(huge), std::numeric_limits<int64_t>::max());
}

}  // namespace
}  // namespace dancelm
