#include "cli_beats.h"

#include <cmath>
#include <cstdio>

#include "audio/beat_file.h"
#include "audio/beat_grid.h"
#include "audio/beat_tracker.h"
#include "audio/wav_reader.h"
#include "base/error.h"

namespace dancelm::cli {

namespace {

std::string fixed(double v, int digits) {
  char text[64];
  std::snprintf(text, sizeof text, "%.*f", digits, v);
  return text;
}

CliBeats from_times(const std::vector<double>& seconds, double fps, const std::string& what,
                    CliBeats out) {
  const ModelBeats mb = beats_for_model(seconds);
  if (mb.beats.size() < 2) throw Error(what + ": fewer than two beats");
  if (!mb.fold.message.empty()) out.messages.push_back(what + ": " + mb.fold.message);
  out.any = true;
  for (double t : mb.beats) out.beat_frames.push_back(t * fps);
  out.messages.push_back(what + ": " + fixed(mb.fold.bpm, 1) + " BPM, first beat at frame " +
                         fixed(out.beat_frames.front(), 2) + " (" +
                         std::to_string(out.beat_frames.size()) + " beats)");
  return out;
}

}  // namespace

std::set<std::string> beat_options() { return {"bpm", "first-beat", "audio", "beats"}; }

CliBeats beats_from_args(const Args& args, double fps) {
  CliBeats out;
  const int sources = args.has("bpm") + args.has("audio") + args.has("beats");
  if (sources > 1) throw Error("--bpm, --audio and --beats are alternatives: give one");
  if (args.has("first-beat") && !args.has("bpm"))
    throw Error(
        "--first-beat F goes with --bpm B (the beats of --audio and --beats are found "
        "in the file)");
  if (args.has("bpm")) {
    const double bpm = args.get_double("bpm", 0.0);
    if (!(bpm >= 0 && bpm <= 1000))
      throw Error("--bpm must be 0 (no beat) to 1000, got " + args.get("bpm"));
    const double first = args.get_double("first-beat", 0.0);
    if (!std::isfinite(first)) throw Error("--first-beat must be a frame number");
    if (bpm == 0) return out;
    const TempoFold fold = fold_tempo(bpm);
    if (!fold.message.empty()) out.messages.push_back("--bpm: " + fold.message);
    out.any = true;
    out.bpm = fold.bpm;
    out.first_beat = first;
    return out;
  }
  if (args.has("beats")) {
    const std::string path = args.get("beats");
    return from_times(read_beat_times(path), fps, path, out);
  }
  if (args.has("audio")) {
    const std::string path = args.get("audio");
    const Audio audio = read_wav(path);
    const BeatTrack track = track_beats(audio.samples, audio.rate);
    if (track.beats.size() < 2)
      throw Error(path + ": no steady beat found in " + fixed(audio.seconds(), 1) +
                  " s of audio (give --bpm or --beats instead)");
    return from_times(track.beats, fps, path, out);
  }
  return out;
}

void apply_beats(const CliBeats& beats, GenerateRequest& request) {
  request.beats.bpm = beats.bpm;
  request.beats.first_beat = beats.first_beat;
  request.beats.beat_frames = beats.beat_frames;
}

}  // namespace dancelm::cli
