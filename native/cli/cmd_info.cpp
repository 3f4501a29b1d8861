// dancelm info MODEL [--json]: what a model file holds.
#include <cstdio>
#include <nlohmann/json.hpp>

#include "args.h"
#include "command.h"
#include "model/model.h"

namespace dancelm::cli {

namespace {

int run_info(const std::vector<std::string>& argv) {
  Args args(argv, {}, {"json"});
  args.expect_positional(1, "MODEL");
  auto model = Model::load(args.positional()[0]);
  const auto info = nlohmann::ordered_json::parse(model->info_json());
  if (args.flag("json")) {
    std::printf("%s\n", info.dump().c_str());
    return 0;
  }
  const auto& c = info["config"];
  std::printf("model       %s (format version %d)\n", model->path().c_str(),
              info["format_version"].get<int>());
  const long long params = static_cast<long long>(info["parameters"].get<int64_t>());
  const double mb = info["weight_bytes"].get<int64_t>() / 1e6;
  if (info["architecture"] == "frame") {
    std::printf(
        "network     frame-level model: temporal transformer %d layers x %d wide, %d "
        "heads; channel decoder %d layers x %d wide, %d heads; %s; %lld parameters "
        "(%.1f MB fp32)\n",
        c["n_layer"].get<int>(), c["n_embd"].get<int>(), c["n_head"].get<int>(),
        c["dec_layer"].get<int>(), c["dec_embd"].get<int>(), c["dec_head"].get<int>(),
        (std::to_string(c["mixtures"].get<int>()) + " logistic components" +
         (c["softmax"].get<bool>() ? " + softmax" : "") + ", linear path over " +
         std::to_string(c["linear_frames"].get<int>()) + " frames")
            .c_str(),
        params, mb);
    std::printf("window      %d frames (%.2f s) after the prefix\n",
                info["window_frames"].get<int>(), info["window_seconds"].get<double>());
  } else {
    std::printf("network     GPT, %d layers x %d wide, %d heads, %lld parameters (%.1f MB fp32)\n",
                c["n_layer"].get<int>(), c["n_embd"].get<int>(), c["n_head"].get<int>(), params,
                mb);
    std::printf("window      %d tokens = %d frames (%.2f s)\n", c["block_size"].get<int>(),
                info["window_frames"].get<int>(), info["window_seconds"].get<double>());
  }
  const auto& spec = info["tokenizer"];
  std::printf("tokenizer   %g fps, %d bins, %d tokens per frame, root channels %s\n",
              spec["fps"].get<double>(), spec["bins"].get<int>(),
              info["tokens_per_frame"].get<int>(), spec["root_channels"].dump().c_str());
  std::string joints;
  for (const auto& j : spec["joints"])
    joints += (joints.empty() ? "" : ", ") + j.get<std::string>();
  std::printf("joints      %s\n", joints.c_str());
  const auto& vocab = info["vocabulary"];
  std::printf("vocabulary  %d tokens (bins 0..%d, SEP %d, BOS %d)\n", vocab["size"].get<int>(),
              vocab["bins"].get<int>() - 1, vocab["sep_id"].get<int>(), vocab["bos_id"].get<int>());
  for (const auto& [group, values] : vocab["conditioning"].items()) {
    std::string list;
    for (const auto& v : values) list += (list.empty() ? "" : ", ") + v.get<std::string>();
    std::printf("  %-9s %s\n", group.c_str(), list.c_str());
  }
  std::printf("provenance  %s\n", info["provenance"].dump().c_str());
  return 0;
}

}  // namespace

Command info_command() {
  return {"info", "show a model file's network, tokenizer, vocabulary and provenance",
          "usage: dancelm info MODEL [--json]\n\n"
          "Prints the model's config, parameter count, window, tokenizer spec,\n"
          "conditioning vocabulary and provenance; --json prints one JSON object.",
          &run_info};
}

}  // namespace dancelm::cli
