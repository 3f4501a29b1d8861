// dancelm score MODEL FILE.bvh [--dancer D] [--genre G] [--music M] [--source S]
//   [--first a,b,...] [--json]
#include <cstdio>
#include <nlohmann/json.hpp>

#include "args.h"
#include "bvh/bvh_clip.h"
#include "cli_conditions.h"
#include "command.h"
#include "generate/score.h"
#include "model/model.h"

namespace dancelm::cli {

namespace {

int run_score(const std::vector<std::string>& argv) {
  auto options = condition_options();
  options.insert("threads");
  options.insert("first");
  options.insert("map");
  Args args(argv, options, {"json"});
  args.expect_positional(2, "MODEL FILE.bvh");
  auto model = Model::load(args.positional()[0]);
  const Clip clip = read_bvh_clip(args.positional()[1], 0.0, args.get("map"));
  const std::vector<std::string> first =
      args.has("first") ? split_list(args.get("first")) : std::vector<std::string>();
  const ScoreReport r = score(*model, clip, conditions_from_args(args), nullptr, 0,
                              static_cast<int>(args.get_int("threads", 0)), first);
  if (args.flag("json")) {
    std::printf("%s\n", r.to_json().c_str());
    return 0;
  }
  std::printf("%s: %d frames at %g fps under %s\n", args.positional()[1].c_str(), r.frames,
              model->tokenizer().spec().fps, model->path().c_str());
  std::printf("bits/frame   %.2f\nbits/token   %.3f\n", r.bits_per_frame, r.bits_per_token);
  if (r.has_contact)  // the contact channels are reported on their own
    std::printf("bits/frame without the contact channels   %.2f\n",
                r.bits_per_frame_without_contact);
  std::printf("per joint (bits/frame):\n");
  for (const auto& [joint, bits] : r.per_joint) std::printf("  %-15s %8.2f\n", joint.c_str(), bits);
  std::printf("  %-15s %8.2f\n", "separator", r.separator_bits_per_frame);
  return 0;
}

}  // namespace

Command score_command() {
  return {"score", "bits/frame of a BVH dance under a model (total and per joint)",
          "usage: dancelm score MODEL FILE.bvh [--dancer D] [--genre G] [--music M]\n"
          "                     [--source S] [--first a,b,...] [--map FILE.json] [--threads N]\n"
          "                     [--json]\n\n"
          "Every token after the conditioning prefix is scored with the model's\n"
          "distribution; dances longer than the window slide it as generation does.\n"
          "--first (frame-level models): joints (or 'root') whose channels come\n"
          "first in each frame's order, as when they are controlled in generation.\n"
          "--map: a rig map (docs/FORMAT.md, Rig maps) naming FILE.bvh's joints.",
          &run_score};
}

}  // namespace dancelm::cli
