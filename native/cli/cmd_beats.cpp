// dancelm beats FILE.wav [--json] [--out BEATS.txt] [--fps F]
#include <cstdio>
#include <fstream>

#include <nlohmann/json.hpp>

#include "args.h"
#include "audio/beat_grid.h"
#include "audio/beat_tracker.h"
#include "audio/wav_reader.h"
#include "base/error.h"
#include "base/output_path.h"
#include "command.h"

namespace dancelm::cli {

namespace {

// Writes the beats file (docs/FORMAT.md, "Beat times") through a temporary name.
void write_beats(const std::vector<double>& beats, const std::string& path,
                 const std::string& from) {
  const std::string tmp = temporary_name(path);
  {
    std::ofstream out(tmp);
    if (!out) throw Error(path + ": cannot write the file");
    out << "# beat times in seconds, tracked by dancelm beats from " << from << "\n";
    char line[32];
    for (double t : beats) {
      std::snprintf(line, sizeof line, "%.4f\n", t);
      out << line;
    }
    if (!out) throw Error(path + ": writing failed");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) throw Error(path + ": cannot rename into place");
}

int run_beats(const std::vector<std::string>& argv) {
  Args args(argv, {"out", "fps"}, {"json"});
  args.expect_positional(1, "FILE.wav");
  const std::string path = args.positional()[0];
  const double fps = args.get_double("fps", 30.0);
  if (!(fps > 0 && fps <= 1000)) throw Error("--fps must be in (0, 1000], got " + args.get("fps"));
  const Audio audio = read_wav(path);
  const BeatTrack track = track_beats(audio.samples, audio.rate);
  const TempoFold fold = fold_tempo(track.bpm);
  if (args.has("out")) write_beats(track.beats, args.get("out"), path);
  if (args.flag("json")) {
    nlohmann::json j = {{"file", path},
                        {"seconds", audio.seconds()},
                        {"rate", audio.rate},
                        {"channels", audio.channels},
                        {"bpm", track.bpm},
                        {"folded_bpm", fold.bpm},
                        {"fold_factor", fold.factor},
                        {"fold_message", fold.message},
                        {"beats", track.beats}};
    j["first_beat"] = track.beats.empty() ? nlohmann::json() : nlohmann::json(track.first_beat());
    std::printf("%s\n", j.dump().c_str());
    return 0;
  }
  if (track.beats.empty()) {
    std::printf("%s: no steady beat found (%.1f s of audio)\n", path.c_str(), audio.seconds());
    return 0;
  }
  std::printf("%s: %.1f BPM, first beat at %.3f s (frame %.2f at %g fps), %zu beats\n",
              path.c_str(), track.bpm, track.first_beat(), track.first_beat() * fps, fps,
              track.beats.size());
  if (!fold.message.empty()) std::printf("%s\n", fold.message.c_str());
  return 0;
}

}  // namespace

Command beats_command() {
  return {"beats", "find the tempo and beat times of a WAV file",
          "usage: dancelm beats FILE.wav [--json] [--out BEATS.txt] [--fps F]\n\n"
          "Tracks the beats of a WAV file (PCM 8/16/24/32 bit or float 32/64 bit,\n"
          "plain or WAVE_FORMAT_EXTENSIBLE, any channels and rate; docs/MUSIC.md)\n"
          "and prints the tempo and the first beat (in seconds, and as a frame at\n"
          "--fps, default 30), or with --json every beat time. --out writes the\n"
          "beat times as a file that `dancelm generate --beats` reads.",
          &run_beats};
}

}  // namespace dancelm::cli
