// dancelm generate MODEL --frames N --out OUT.bvh [--prompt FILE.bvh]
//   [--control a,b,... --control-from FILE.bvh] [--dancer D] [--genre G] [--music M]
//   [--seed S] [--variations V] [--temperature T] [--top-k K] [--top-p P]
//   [--underscore-names]
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <set>

#include "args.h"
#include "base/error.h"
#include "base/output_path.h"
#include "bvh/bvh_clip.h"
#include "bvh/bvh_writer.h"
#include "cli_beats.h"
#include "cli_conditions.h"
#include "command.h"
#include "generate/feet_on_floor.h"
#include "generate/generate.h"
#include "generate/sampling_settings.h"

namespace dancelm::cli {

namespace {

// The file of variation v (0-based) of `count`: OUT.bvh, OUT.v2.bvh, OUT.v3.bvh, ... as the
// add-on and scripts/blender/generate.py name them; with `underscore` (--underscore-names, the
// CLI's naming before) OUT_1.bvh ... OUT_V.bvh when there are several.
std::string variation_path(const std::string& out, int v, int count, bool underscore) {
  if (count == 1 || (v == 0 && !underscore)) return out;
  const auto dot = out.rfind('.');
  const auto slash = out.rfind('/');
  const bool has_ext = dot != std::string::npos && (slash == std::string::npos || dot > slash);
  const std::string stem = has_ext ? out.substr(0, dot) : out;
  const std::string ext = has_ext ? out.substr(dot) : ".bvh";
  return stem + (underscore ? "_" : ".v") + std::to_string(v + 1) + ext;
}

void draw_progress(int done, int total, double seconds) {
  const int width = 30;
  const int filled = total > 0 ? done * width / total : width;
  std::fprintf(stderr, "\rgenerating [%s%s] %d/%d frames, %.1f frames/s",
               std::string(filled, '#').c_str(), std::string(width - filled, ' ').c_str(), done,
               total, seconds > 0 ? done / seconds : 0.0);
  if (done == total) std::fprintf(stderr, "\n");
  std::fflush(stderr);
}

// The sampling settings' options (--temperature, --top-k, ...), defaults and limits come from
// the native table (sampling_settings.h); their values are checked by generate().
void read_sampling_options(const Args& args, GenerateRequest& r) {
  auto value = [&args](const char* name) {
    const SamplingSetting& s = sampling_setting(name);
    return s.kind == SettingKind::kInt
               ? static_cast<double>(args.get_int(s.cli, static_cast<long>(s.default_value)))
               : args.get_double(s.cli, s.default_value);
  };
  r.seed = static_cast<uint64_t>(value("seed"));
  r.variations = static_cast<int>(value("variations"));
  r.sampling.temperature = value("temperature");
  r.sampling.top_k = static_cast<int>(value("top_k"));
  r.sampling.top_p = value("top_p");
  // Left out: the model file's recommended guidance (generate.h).
  if (args.has("guidance")) r.guidance = value("guidance");
  // --feet-on-floor / --no-feet-on-floor; neither: on for models with contact channels.
  const std::string feet = sampling_setting("feet_on_floor").cli;
  if (args.flag(feet) && args.flag("no-" + feet))
    throw Error("--" + feet + " and --no-" + feet + " contradict each other");
  if (args.flag(feet)) r.feet_on_floor = true;
  if (args.flag("no-" + feet)) r.feet_on_floor = false;
}

// A bool setting is two flags, --NAME and --no-NAME; every other setting takes a value.
void add_sampling_options(std::set<std::string>& options, std::set<std::string>& flags) {
  for (const auto& s : sampling_settings())
    if (s.kind == SettingKind::kBool) {
      flags.insert(s.cli);
      flags.insert("no-" + s.cli);
    } else {
      options.insert(s.cli);
    }
}

// "Defaults: seed 0, temperature 1, top-k 0, ..." from the table.
std::string sampling_defaults_text() {
  std::string text = "Sampling options and their defaults:";
  for (const auto& s : sampling_settings()) {
    char value[32];
    std::snprintf(value, sizeof value, "%g", s.default_value);
    if (s.kind == SettingKind::kBool)
      text += "\n  --" + s.cli + " / --no-" + s.cli + " (default " +
              (s.default_value != 0.0 ? "on" : "off") + "): " + s.description;
    else
      text += "\n  --" + s.cli + " (default " + value + "): " + s.description;
  }
  return text;
}

int run_generate(const std::vector<std::string>& argv) {
  auto options = condition_options();
  for (const char* o : {"frames", "out", "prompt", "control", "control-from", "threads", "map"})
    options.insert(o);
  std::set<std::string> flags = {"quiet", "underscore-names"};
  add_sampling_options(options, flags);
  for (const auto& o : beat_options()) options.insert(o);
  Args args(argv, options, flags);
  args.expect_positional(1, "MODEL");
  if (!args.has("frames")) throw Error("--frames N is required");
  if (!args.has("out")) throw Error("--out OUT.bvh is required");

  GenerateRequest r;
  r.frames = static_cast<int>(args.get_int("frames", 0));
  r.conditions = conditions_from_args(args);
  read_sampling_options(args, r);
  r.threads = static_cast<int>(args.get_int("threads", 0));
  if (args.has("control") != args.has("control-from"))
    throw Error("--control JOINTS and --control-from FILE.bvh go together");
  if (args.has("control")) {
    r.control_joints = split_list(args.get("control"));
    if (r.control_joints.empty()) throw Error("--control names no joints");
  }

  // Every variation's file is known now: refuse an unwritable one before the work.
  const std::string out = args.get("out");
  for (int v = 0; v < std::clamp(r.variations, 1, sampling_defaults::kMaxVariations); ++v)
    check_output_file(variation_path(out, v, r.variations, args.flag("underscore-names")));

  auto model = Model::load(args.positional()[0]);
  warn_condition_combinations(*model, r.conditions);
  if (args.has("prompt")) r.prompt = read_bvh_clip(args.get("prompt"), 0.0, args.get("map"));
  if (args.has("control-from")) r.control = read_bvh_clip(args.get("control-from"));

  const bool show = !args.flag("quiet");
  // --bpm/--first-beat, --audio or --beats (cli_beats.h), on the timeline of --control-from.
  const CliBeats beats = beats_from_args(args, model->tokenizer().spec().fps);
  if (show)
    for (const auto& m : beats.messages) std::fprintf(stderr, "%s\n", m.c_str());
  apply_beats(beats, r);
  const auto started = std::chrono::steady_clock::now();
  auto progress = [&](int done, int total) {
    if (!show) return;
    const double s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    // Redraw about ten times a second, and at the end.
    static double last = -1.0;
    if (done == total || s - last >= 0.1) {
      last = s;
      draw_progress(done, total, s);
    }
  };
  const Generation g = generate(*model, r, progress);
  if (show && r.feet_on_floor.value_or(false) && !g.feet_on_floor)
    std::fprintf(stderr,
                 "feet on the floor: this model has no contact channels, nothing to plant\n");
  for (int v = 0; v < r.variations; ++v) {
    const std::string path = variation_path(out, v, r.variations, args.flag("underscore-names"));
    write_bvh(g.clips[v], path);
    if (show) std::fprintf(stderr, "wrote %s (%d frames)\n", path.c_str(), g.clips[v].frames());
    if (show && g.feet_on_floor) {
      const ContactSummary c = summarize_contact(g.contact[v]);
      std::fprintf(stderr,
                   "  feet on the floor: %d of %d foot-frames planted, %d held by IK beside the "
                   "anchor (error mean %.1f mm, max %.1f mm)\n",
                   c.planted_foot_frames, 2 * c.frames, c.held_foot_frames, 1000.0 * c.mean_error,
                   1000.0 * c.max_error);
    }
  }
  return 0;
}

}  // namespace

Command generate_command() {
  return {"generate", "generate or continue a dance with a model, written as BVH",
          "usage: dancelm generate MODEL --frames N --out OUT.bvh [--prompt FILE.bvh]\n"
          "         [--control a,b,... --control-from FILE.bvh] [--dancer D]\n"
          "         [--genre G] [--music M] [--source S] [--seed S] [--variations V]\n"
          "         [--temperature T] [--top-k K] [--top-p P] [--threads N] [--quiet]\n"
          "         [--guidance S] [--feet-on-floor | --no-feet-on-floor]\n"
          "         [--underscore-names] [--map FILE.json]\n"
          "         [--bpm B [--first-beat F] | --audio FILE.wav | --beats FILE]\n\n"
          "Generates N frames at the model's fps (continuing --prompt when given)\n"
          "and writes them on the SMPL skeleton. --control names joints (SMPL names,\n"
          "or 'root') whose channels are taken from --control-from over the\n"
          "generated range; that file's timeline starts with the prompt's first\n"
          "frame. With V > 1 variations they are OUT.bvh, OUT.v2.bvh ... OUT.vV.bvh\n"
          "(as the Blender add-on names them); --underscore-names writes\n"
          "OUT_1.bvh ... OUT_V.bvh instead (the naming before).\n"
          "--map: a rig map (docs/FORMAT.md, Rig maps) naming the prompt's joints.\n"
          "Beats (models with beat inputs; docs/MUSIC.md): --bpm B with a beat on\n"
          "frame --first-beat F (at the model's fps, fractions allowed; 0 is the\n"
          "prompt's first frame), or the beats tracked in --audio FILE.wav, or a file\n"
          "of beat times --beats FILE (seconds; 0 is the prompt's first frame). A\n"
          "tempo outside 80-135 BPM is halved or doubled, and a line says so.\n" +
              sampling_defaults_text(),
          &run_generate};
}

}  // namespace dancelm::cli
