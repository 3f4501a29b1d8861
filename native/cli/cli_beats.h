// The beats of `dancelm generate`: --bpm B [--first-beat F], --audio FILE.wav or --beats
// FILE (one of them), parsed, checked and turned into the request's beats (docs/FORMAT.md
// 5.2). Frame 0 of --first-beat (a frame at the model's fps, fractions allowed) and time 0 of
// --audio and --beats are the prompt's first frame (without a prompt, the first generated
// frame). A tempo outside the model's 80-135 BPM is folded to its half or double, and the
// message says so.
#pragma once
#include <set>
#include <string>
#include <vector>

#include "args.h"
#include "generate/generate.h"

namespace dancelm::cli {

struct CliBeats {
  bool any = false;                   // false: no beat option given (or --bpm 0)
  double bpm = 0.0;                   // --bpm, folded (0 with beat_frames)
  double first_beat = 0.0;            // --first-beat, in frames
  std::vector<double> beat_frames;    // --audio or --beats: beat times in frames, folded
  std::vector<std::string> messages;  // for the user (folding, what the tracker found)
};

// The option names above, for Args.
std::set<std::string> beat_options();
// dancelm::Error for two sources at once, --first-beat without --bpm, values out of range,
// unreadable files or audio without a steady beat.
CliBeats beats_from_args(const Args& args, double model_fps);

// The beats into the request (GenerateRequest::beats, the timeline Model.generate and the
// add-on use too).
void apply_beats(const CliBeats& beats, GenerateRequest& request);

}  // namespace dancelm::cli
