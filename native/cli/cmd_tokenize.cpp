// dancelm tokenize: a BVH take -> token ids, text form and quantization report.
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>

#include "args.h"
#include "base/error.h"
#include "bvh/bvh_clip.h"
#include "command.h"
#include "tokens/quantization_report.h"
#include "tokens/tokenizer.h"

namespace dancelm::cli {
namespace {

const char* kUsage =
    "usage: dancelm tokenize FILE.bvh [--fps N] [--bins N] [--joints a,b,...] [--spec SPEC.json]\n"
    "                        [--percentile P] [--map FILE.json] [--text] [--json]\n"
    "\n"
    "Reads a BVH take (any supported skeleton), maps it onto SMPL and tokenizes it.\n"
    "Channel ranges are fitted on the take itself (robust percentiles, --percentile, default\n"
    "0.1) unless --spec names a tokenizer spec (JSON, docs/FORMAT.md), e.g. a model's.\n"
    "\n"
    "  --fps N        token frame rate (default 30)\n"
    "  --bins N       bins per channel (default 256, at most 512)\n"
    "  --joints LIST  kept SMPL joints, comma-separated (default: the paper's 13)\n"
    "  --source-fps N override the frame rate the file states\n"
    "  --map FILE.json  map the file's joints onto SMPL as this rig map says\n"
    "                 (docs/FORMAT.md, Rig maps) instead of detecting them\n"
    "  --text         print the text form (one word per frame) on stdout\n"
    "  --json         print one JSON object: frames, tokens, mean_abs_error_deg,\n"
    "                 max_abs_error_deg, per_joint, root\n"
    "Without --text or --json, prints a one-line summary.";

std::string read_text_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open the tokenizer spec");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

int run(const std::vector<std::string>& argv) {
  const Args args(argv, {"fps", "bins", "joints", "spec", "percentile", "source-fps", "map"},
                  {"text", "json"});
  args.expect_positional(1, "FILE.bvh");
  const std::string path = args.positional()[0];
  const double source_fps = args.get_double("source-fps", 0.0);

  // Options are checked before the file is read, so their errors come first.
  TokenizerSpec spec;
  if (args.has("spec")) {
    if (args.has("fps") || args.has("bins") || args.has("joints"))
      throw Error("--spec fixes fps, bins and joints: do not combine it with them");
    spec = TokenizerSpec::from_json(read_text_file(args.get("spec")), args.get("spec"));
  } else {
    TokenizerSpec base = TokenizerSpec::default_spec();
    base.fps = args.get_double("fps", base.fps);
    base.bins = static_cast<int>(args.get_int("bins", base.bins));
    if (args.has("joints")) {
      base.joints = split_list(args.get("joints"));
      base.channels.clear();
      for (const auto& name : TokenizerSpec::channel_names(base.joints, base.root_channels))
        base.channels.push_back({name, -1.0, 1.0});
    }
    base.validate("tokenize options");
    spec = base;
  }
  const Clip clip = read_bvh_clip(path, source_fps, args.get("map"));
  if (!args.has("spec")) spec = Tokenizer::fit(spec, {clip}, args.get_double("percentile", 0.1));
  const Tokenizer tokenizer(spec);
  const std::vector<int> ids = tokenizer.encode(clip, {});
  const QuantizationReport report = tokenizer.quantization_report(clip);
  if (args.flag("text")) std::cout << tokenizer.to_text(ids) << "\n";
  if (args.flag("json")) std::cout << report.to_json() << "\n";
  if (!args.flag("text") && !args.flag("json"))
    std::printf(
        "%s: %d frames at %g fps, %zu tokens (%d per frame), mean error %.3f deg, max %.3f deg\n",
        path.c_str(), report.frames, spec.fps, ids.size(), tokenizer.tokens_per_frame(),
        report.mean_abs_error_deg, report.max_abs_error_deg);
  return 0;
}

}  // namespace

Command tokenize_command() {
  return {"tokenize", "BVH take -> tokens, text form, quantization report", kUsage, &run};
}

}  // namespace dancelm::cli
