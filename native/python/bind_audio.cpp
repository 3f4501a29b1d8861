// Binding of the audio layer (native/core/audio): read_wav, track_beats, beat_grid and the
// beat helpers the CLI and the add-on share (steady_beats, fold_tempo, beats_for_model,
// read_beat_times). Samples cross as float32 numpy arrays, beat times as float64 ones.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "audio/beat_file.h"
#include "audio/beat_grid.h"
#include "audio/beat_tracker.h"
#include "audio/wav_reader.h"
#include "base/error.h"
#include "bindings.h"

namespace dancelm::python {

namespace {

namespace py = pybind11;
using FloatArray = py::array_t<float, py::array::c_style | py::array::forcecast>;
using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

std::vector<float> samples_from(const FloatArray& a) {
  if (a.ndim() != 1)
    throw Error("samples: expected a 1-D array (mono), got " + std::to_string(a.ndim()) + "-D");
  return std::vector<float>(a.data(), a.data() + a.size());
}

std::vector<double> times_from(const DoubleArray& a, const std::string& field) {
  if (a.ndim() != 1)
    throw Error(field + ": expected a 1-D array of times, got " + std::to_string(a.ndim()) + "-D");
  return std::vector<double>(a.data(), a.data() + a.size());
}

py::array_t<double> array_of(const std::vector<double>& v) {
  py::array_t<double> out(static_cast<ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), out.mutable_data());
  return out;
}

py::dict fold_dict(const TempoFold& f) {
  py::dict d;
  d["bpm"] = f.bpm;
  d["factor"] = f.factor;
  d["message"] = f.message;
  return d;
}

py::dict read_wav_py(const std::string& path) {
  Audio audio;
  {
    py::gil_scoped_release release;
    audio = read_wav(path);
  }
  py::array_t<float> samples(static_cast<ssize_t>(audio.samples.size()));
  std::copy(audio.samples.begin(), audio.samples.end(), samples.mutable_data());
  py::dict d;
  d["path"] = path;
  d["samples"] = samples;
  d["rate"] = audio.rate;
  d["channels"] = audio.channels;
  d["bits"] = audio.bits;
  d["encoding"] = audio.encoding;
  d["extensible"] = audio.extensible;
  d["seconds"] = audio.seconds();
  return d;
}

py::dict track_beats_py(const FloatArray& samples, double rate, double prior_bpm, double min_bpm,
                        double max_bpm, double tightness) {
  BeatTrackerOptions o;
  o.prior_bpm = prior_bpm;
  o.min_bpm = min_bpm;
  o.max_bpm = max_bpm;
  o.tightness = tightness;
  const std::vector<float> mono = samples_from(samples);
  BeatTrack track;
  double tempo = 0.0;
  {
    py::gil_scoped_release release;
    const OnsetEnvelope env = onset_envelope(mono, rate);
    tempo = estimate_tempo(env, o);
    track = track_beats(env, o);
  }
  py::dict d;
  d["bpm"] = track.bpm;
  d["beats"] = array_of(track.beats);
  d["first_beat"] = track.beats.empty() ? py::object(py::none()) : py::float_(track.first_beat());
  d["tempo_estimate"] = tempo;
  d["envelope_fps"] = track.envelope_fps;
  return d;
}

py::dict beat_grid_py(const DoubleArray& beats, double fps, int frames, double start_time) {
  const std::vector<BeatFrame> grid =
      beat_grid(times_from(beats, "beats"), fps, frames, start_time);
  py::array_t<bool> has(frames);
  py::array_t<double> phase(frames), bpm(frames);
  for (int f = 0; f < frames; ++f) {
    has.mutable_at(f) = grid[f].has_beat;
    phase.mutable_at(f) = grid[f].phase;
    bpm.mutable_at(f) = grid[f].bpm;
  }
  py::dict d;
  d["has_beat"] = has;
  d["phase"] = phase;
  d["bpm"] = bpm;
  return d;
}

}  // namespace

void bind_audio(py::module_& m) {
  m.def("read_wav", &read_wav_py, py::arg("path"),
        "Reads a WAV file (PCM 8/16/24/32 bit or float 32/64 bit, plain or "
        "WAVE_FORMAT_EXTENSIBLE, any channels and rate): dict with samples (float32, mono: the "
        "channels' mean), rate, channels, bits, encoding ('pcm' or 'float'), extensible, "
        "seconds, path. A damaged or lying file raises ValueError naming it and the problem.");
  m.def("track_beats", &track_beats_py, py::arg("samples"), py::arg("rate"),
        py::arg("prior_bpm") = BeatTrackerOptions{}.prior_bpm,
        py::arg("min_bpm") = BeatTrackerOptions{}.min_bpm,
        py::arg("max_bpm") = BeatTrackerOptions{}.max_bpm,
        py::arg("tightness") = BeatTrackerOptions{}.tightness,
        "The beats of mono samples at `rate` Hz (docs/MUSIC.md): dict with bpm (from the beats; "
        "0 when none), beats (seconds, float64), first_beat (None when none), tempo_estimate "
        "(the autocorrelation's tempo) and envelope_fps. Releases the GIL.");
  m.def("beat_grid", &beat_grid_py, py::arg("beats"), py::arg("fps"), py::arg("frames"),
        py::arg("start_time") = 0.0,
        "Per frame (frame k at start_time + k / fps) from increasing beat times (seconds): dict "
        "of arrays has_beat (bool), phase (in [0, 1)) and bpm; the sampler's beat inputs.");
  m.def(
      "steady_beats",
      [](double bpm, double first_beat, double start, double end) {
        return array_of(steady_beats(bpm, first_beat, start, end));
      },
      py::arg("bpm"), py::arg("first_beat"), py::arg("start"), py::arg("end"),
      "Beat times (seconds) of a steady tempo with a beat at first_beat, covering start..end.");
  m.def(
      "fold_tempo", [](double bpm) { return fold_dict(fold_tempo(bpm)); }, py::arg("bpm"),
      "A tempo folded into the model's range (MODEL_BPM_RANGE) by halving or doubling: dict "
      "with bpm, factor and message (for the user; empty when nothing was folded).");
  m.def(
      "beats_for_model",
      [](const DoubleArray& beats) {
        const ModelBeats mb = beats_for_model(times_from(beats, "beats"));
        py::dict d = fold_dict(mb.fold);
        d["beats"] = array_of(mb.beats);
        d["detected_bpm"] = mb.detected_bpm;
        return d;
      },
      py::arg("beats"),
      "Beat times made ready for the model: dict with beats (folded with the tempo), "
      "detected_bpm, bpm (folded), factor and message.");
  m.def(
      "read_beat_times", [](const std::string& path) { return array_of(read_beat_times(path)); },
      py::arg("path"),
      "A file of beat times (docs/FORMAT.md, 'Beat times'): seconds, float64. Bad lines raise "
      "ValueError naming the file and line.");
  m.def(
      "parse_beat_times",
      [](const std::string& text, const std::string& source) {
        return array_of(parse_beat_times(text, source));
      },
      py::arg("text"), py::arg("source") = "beats",
      "parse_beat_times(text, source): as read_beat_times, from text.");
  m.attr("MODEL_BPM_RANGE") = py::make_tuple(kModelMinBpm, kModelMaxBpm);
}

}  // namespace dancelm::python
