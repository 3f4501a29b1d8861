// Beats as the sampler reads them: per generated frame, whether the frame has a beat grid,
// its phase within the beat and the local tempo. The one function from beat times to
// per-frame values (beat_grid), the beat times of a steady tempo (steady_beats), and the
// folding of a tempo into the range the model learned (fold_tempo, fold_beats).
//
// Times are seconds on one timeline: in the CLI time 0 is the prompt's first frame (without
// a prompt, the first generated frame); in Blender the scene's frame 1... as the caller maps
// them. Frame k of a grid is at start_time + k / fps.
#pragma once
#include <string>
#include <vector>

namespace dancelm {

struct BeatFrame {
  bool has_beat = false;  // false: "no beat" (phase and bpm 0)
  double phase = 0.0;     // in [0, 1): 0 on a beat, 0.5 halfway to the next
  double bpm = 0.0;       // 60 over the gap of the beats around the frame
};

// Per frame (`frames` of them at `fps`, frame 0 at `start_time`) from increasing beat times
// (seconds). Between two beats the phase runs linearly from 0 to 1, so a drifting tempo is
// followed beat by beat; before the first beat and after the last the nearest gap is
// extended (docs/FORMAT.md 5.2). With fewer than two beats no frame has a beat.
// dancelm::Error for non-finite or non-increasing times, fps <= 0 or frames < 0. A request's
// beat_frames (frames at the model's fps) are beat times frame / fps with start_time 0.
std::vector<BeatFrame> beat_grid(const std::vector<double>& beat_times, double fps, int frames,
                                 double start_time = 0.0);

// The beats of a steady tempo with a beat at `first_beat` (seconds), covering [from, to]
// (one beat before and after it as well). dancelm::Error for bpm outside (0, 1000], to < from
// or non-finite values.
std::vector<double> steady_beats(double bpm, double first_beat, double from, double to);

// The tempo range the model learned, and a tempo folded into it by halving or doubling.
constexpr double kModelMinBpm = 80.0;
constexpr double kModelMaxBpm = 135.0;

struct TempoFold {
  double bpm = 0.0;     // the folded tempo
  double factor = 1.0;  // folded = detected * factor (a power of two)
  std::string message;  // for the user when factor != 1 or the tempo stays outside; else ""
};

// The power of two that brings `bpm` into [lo, hi]; a tempo no power of two brings in
// (between hi and 2 lo, when hi < 2 lo) goes to the nearest end's side (in octaves) and the
// message says it stays outside. bpm <= 0 (no beat) is returned as it is.
TempoFold fold_tempo(double bpm, double lo = kModelMinBpm, double hi = kModelMaxBpm);

// Beat times for a tempo folded by `factor`: 1/2 keeps every other beat (from the first),
// 2 adds one halfway between each pair; other powers of two repeat that.
std::vector<double> fold_beats(const std::vector<double>& beats, double factor);

// The tempo of beat times: 60 over the slope of a least-squares line through (index, time);
// 0 for fewer than two beats.
double beats_bpm(const std::vector<double>& beats);

// Beats made ready for the model: their tempo (beats_bpm) folded into the model's range
// (fold_tempo) and the beats with it (fold_beats). The CLI and the add-on both use this.
struct ModelBeats {
  std::vector<double> beats;
  double detected_bpm = 0.0;  // before folding
  TempoFold fold;             // fold.bpm: the tempo the model gets
};
ModelBeats beats_for_model(const std::vector<double>& beats);

}  // namespace dancelm
