// Bindings of the model: Model.load, info, generate, score, a Decoder for raw logits (parity
// tests, benchmarks), CancelToken and the Cancelled exception. The GIL is released while
// the native code runs; progress callbacks take it back only for the call.
#include <pybind11/functional.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <vector>

#include "base/error.h"
#include "bindings.h"
#include "generate/context_window.h"
#include "generate/feet_on_floor.h"
#include "generate/generate.h"
#include "generate/sampler.h"
#include "generate/sampling_settings.h"
#include "generate/score.h"
#include "kernels/kernels.h"
#include "model/model.h"
#include "model/safetensors.h"
#include "numpy_convert.h"

namespace dancelm::python {

namespace {

// pybind11 holders cannot be shared_ptr<const T>; the model is never modified.
using ModelPtr = std::shared_ptr<Model>;

// Cancels a run from any thread: token.cancel() sets a flag the run checks before every
// model call.
struct CancelToken {
  std::shared_ptr<std::atomic<bool>> flag = std::make_shared<std::atomic<bool>>(false);
};

// A KV cache on a model, fed by hand: feed((B, n) ids) -> (B, n, vocab) logits.
struct Decoder {
  ModelPtr model;
  KVCache cache;
  Decoder(ModelPtr m, int batch)
      : model(std::move(m)), cache(model->transformer().new_cache(batch)) {}
};

py::array_t<float> decoder_feed(Decoder& d, const IntArray& ids) {
  if (ids.ndim() != 2 || ids.shape(0) != d.cache.batch())
    throw Error("Decoder.feed: expected ids of shape (" + std::to_string(d.cache.batch()) + ", n)");
  const int n = static_cast<int>(ids.shape(1));
  std::vector<int> tokens(ids.data(), ids.data() + ids.size());
  std::vector<float> logits;
  {
    py::gil_scoped_release release;
    d.model->transformer().forward(d.cache, tokens, n, Logits::kAll, &logits);
  }
  const ssize_t V = d.model->vocab_size();
  py::array_t<float> out({static_cast<ssize_t>(d.cache.batch()), static_cast<ssize_t>(n), V});
  std::copy(logits.begin(), logits.end(), out.mutable_data());
  return out;
}

// The beats of a request or a scored clip (beat_inputs.h): a tempo and first beat, explicit
// beat times, or per-frame arrays; None for those not given.
BeatRequest beats_from(double bpm, double first_beat, const py::object& beat_frames,
                       const py::object& frame_bpm, const py::object& frame_phase) {
  BeatRequest b;
  b.bpm = bpm;
  b.first_beat = first_beat;
  if (!beat_frames.is_none()) b.beat_frames = beat_frames.cast<std::vector<double>>();
  if (!frame_bpm.is_none()) b.frame_bpm = frame_bpm.cast<std::vector<double>>();
  if (!frame_phase.is_none()) b.frame_phase = frame_phase.cast<std::vector<double>>();
  return b;
}

// Per variation, what the contact step did: a summary (feet_on_floor.h) plus per frame the
// anchor (-1: none), the feet planted (frames x 2) and each planted ankle's distance from its
// plant (frames x 2, metres).
py::list contact_reports(const Generation& g) {
  py::list out;
  for (const auto& reports : g.contact) {
    py::dict d = json_loads(summarize_contact(reports).to_json());
    const auto T = static_cast<ssize_t>(reports.size());
    py::array_t<int> anchor(T);
    py::array_t<bool> planted({T, static_cast<ssize_t>(kFeet)});
    py::array_t<double> error({T, static_cast<ssize_t>(kFeet)});
    for (ssize_t t = 0; t < T; ++t) {
      anchor.mutable_at(t) = reports[t].anchor;
      for (int f = 0; f < kFeet; ++f) {
        planted.mutable_at(t, f) = reports[t].planted[f];
        error.mutable_at(t, f) = reports[t].error[f];
      }
    }
    d["anchor"] = anchor;
    d["planted"] = planted;
    d["error"] = error;
    out.append(d);
  }
  return out;
}

py::object model_generate(const ModelPtr& model, int frames, const py::object& conditions,
                          const py::object& prompt, const py::object& control,
                          const std::vector<std::string>& control_joints, uint64_t seed,
                          int variations, double temperature, int top_k, double top_p,
                          const py::object& progress, const py::object& cancel, int keep_frames,
                          int threads, bool return_tokens, const py::object& guidance, double bpm,
                          double first_beat, const py::object& beat_frames,
                          const py::object& frame_bpm, const py::object& frame_phase,
                          const py::object& feet_on_floor, const py::object& floor,
                          bool return_contact) {
  GenerateRequest r;
  if (!guidance.is_none()) r.guidance = guidance.cast<double>();
  if (!feet_on_floor.is_none()) r.feet_on_floor = feet_on_floor.cast<bool>();
  if (!floor.is_none()) r.floor = floor.cast<double>();
  r.beats = beats_from(bpm, first_beat, beat_frames, frame_bpm, frame_phase);
  r.frames = frames;
  r.conditions = conditions_from(conditions);
  if (!prompt.is_none()) r.prompt = prompt.cast<Clip>();
  if (!control.is_none()) r.control = control.cast<Clip>();
  r.control_joints = control_joints;
  r.seed = seed;
  r.variations = variations;
  r.sampling.temperature = temperature;
  r.sampling.top_k = top_k;
  r.sampling.top_p = top_p;
  r.keep_frames = keep_frames;
  r.threads = threads;

  auto flag = cancel.is_none() ? std::make_shared<std::atomic<bool>>(false)
                               : cancel.cast<CancelToken&>().flag;
  ProgressCallback callback;
  if (!progress.is_none()) {
    // A callback returning False cancels the run.
    callback = [&progress, flag](int done, int total) {
      py::gil_scoped_acquire acquire;
      py::object answer = progress(done, total);
      if (!answer.is_none() && !answer.cast<bool>()) flag->store(true);
    };
  }
  Generation g;
  {
    py::gil_scoped_release release;
    g = generate(*model, r, callback, flag.get());
  }
  py::list clips = py::cast(g.clips);
  if (!return_tokens && !return_contact) return std::move(clips);
  py::list result;
  result.append(clips);
  if (return_tokens) {
    py::list tokens;
    for (const auto& t : g.tokens) {
      py::array_t<int> a(static_cast<ssize_t>(t.size()));
      std::copy(t.begin(), t.end(), a.mutable_data());
      tokens.append(a);
    }
    result.append(tokens);
  }
  if (return_contact) result.append(contact_reports(g));
  return py::tuple(result);
}

// One variation's sampling chain (sampler.h) on its own seeded stream, for token loops
// written outside the native sampler (the PyTorch reference decoding of the benchmarks): the
// same grammar mask, temperature, top-k, top-p and draw as Model.generate, so there is one
// sampler.
struct VariationSampler {
  SamplingParams params;
  Rng rng;
};

VariationSampler make_sampler(uint64_t seed, int variation, double temperature, int top_k,
                              double top_p) {
  if (variation < 0)
    throw Error("Sampler: variation must be >= 0, got " + std::to_string(variation));
  VariationSampler s{{temperature, top_k, top_p}, Rng(variation_seed(seed, variation))};
  s.params.validate();
  return s;
}

int sampler_sample(VariationSampler& s,
                   const py::array_t<float, py::array::c_style | py::array::forcecast>& logits,
                   int allowed_begin, int allowed_end) {
  if (logits.ndim() != 1)
    throw Error("Sampler.sample: logits must be one row (1-D), got " +
                std::to_string(logits.ndim()) + " dimensions");
  const int n = static_cast<int>(logits.shape(0));
  if (allowed_end < 0) allowed_end = n;
  if (allowed_begin < 0 || allowed_begin >= allowed_end || allowed_end > n)
    throw Error("Sampler.sample: the allowed ids [" + std::to_string(allowed_begin) + ", " +
                std::to_string(allowed_end) + ") must be a non-empty range within the " +
                std::to_string(n) + " logits");
  return sample_token(logits.data(), allowed_begin, allowed_end, s.params, s.rng);
}

// dancelm_native.SAMPLING_SETTINGS: the native table (sampling_settings.h) as a tuple of dicts
// with name, cli, type ("int", "float" or "bool"), default, min, max (None: no limit) and
// min_exclusive, description.
py::tuple sampling_settings_table() {
  py::list out;
  for (const auto& s : sampling_settings()) {
    py::dict d;
    const bool is_int = s.kind == SettingKind::kInt, is_bool = s.kind == SettingKind::kBool;
    auto value = [is_int](double v) -> py::object {
      if (!std::isfinite(v)) return py::none();
      if (is_int) return py::int_(static_cast<long long>(v));
      return py::float_(v);
    };
    d["name"] = s.name;
    d["cli"] = s.cli;
    d["type"] = is_bool ? "bool" : is_int ? "int" : "float";
    // A bool's default is True or False, and it has no limits.
    d["default"] = is_bool ? py::bool_(s.default_value != 0.0) : value(s.default_value);
    d["min"] = is_bool ? py::none() : value(s.min);
    d["max"] = is_bool ? py::none() : value(s.max);
    d["min_exclusive"] = s.min_exclusive;
    d["description"] = s.description;
    out.append(d);
  }
  return py::tuple(out);
}

py::dict model_score(const ModelPtr& model, const Clip& clip, const py::object& conditions,
                     const py::object& cancel, int keep_frames, int threads,
                     const std::vector<std::string>& first_joints, double bpm, double first_beat,
                     const py::object& beat_frames, const py::object& frame_bpm,
                     const py::object& frame_phase) {
  const Conditions c = conditions_from(conditions);
  const BeatRequest beats = beats_from(bpm, first_beat, beat_frames, frame_bpm, frame_phase);
  auto flag = cancel.is_none() ? nullptr : cancel.cast<CancelToken&>().flag;
  ScoreReport report;
  {
    py::gil_scoped_release release;
    report = score(*model, clip, c, flag.get(), keep_frames, threads, first_joints, beats);
  }
  py::dict out = json_loads(report.to_json());
  py::array_t<double> bits(static_cast<ssize_t>(report.token_bits.size()));
  std::copy(report.token_bits.begin(), report.token_bits.end(), bits.mutable_data());
  out["token_bits"] = bits;
  return out;
}

// GFLOP/s of the packed matrix product on rows x inputs -> outputs with `threads` threads, the
// median of `repeats` timed calls (benchmarks: the FLOP ceiling beside the sampler's speed).
double kernel_linear_gflops(int rows, int inputs, int outputs, int threads, int repeats) {
  if (rows < 1 || inputs < 1 || outputs < 1 || threads < 1 || repeats < 1)
    throw Error("kernel_linear_gflops: every size, threads and repeats must be at least 1");
  std::vector<float> X(static_cast<size_t>(rows) * inputs),
      W(static_cast<size_t>(outputs) * inputs);
  for (size_t i = 0; i < X.size(); ++i) X[i] = static_cast<float>(i % 97) * 0.01f;
  for (size_t i = 0; i < W.size(); ++i) W[i] = static_cast<float>(i % 89) * 0.01f;
  const kernels::PackedMatrix P(W.data(), outputs, inputs);
  std::vector<float> Y(static_cast<size_t>(rows) * outputs);
  std::vector<double> seconds;
  py::gil_scoped_release release;
  for (int i = 0; i <= repeats; ++i) {  // the first call warms the caches, untimed
    const auto t0 = std::chrono::steady_clock::now();
    kernels::linear(X.data(), rows, P, nullptr, Y.data(), false, threads);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (i > 0) seconds.push_back(s);
  }
  std::sort(seconds.begin(), seconds.end());
  return 2.0 * rows * inputs * outputs / seconds[seconds.size() / 2] / 1e9;
}

}  // namespace

void bind_model(py::module_& m) {
  py::register_exception<Cancelled>(m, "Cancelled", PyExc_RuntimeError);
  m.attr("MODEL_FORMAT_VERSION") = kModelFormatVersion;
  m.attr("SAMPLING_SETTINGS") = sampling_settings_table();
  m.attr("SAFETENSORS_MAX_HEADER_BYTES") = kMaxSafetensorsHeaderBytes;
  py::class_<VariationSampler>(m, "Sampler",
                               "The native sampling chain (grammar mask, temperature, top-k, "
                               "top-p, draw) on one variation's random stream, as "
                               "Model.generate draws that variation's tokens.")
      .def(py::init(&make_sampler), py::arg("seed") = sampling_defaults::kSeed,
           py::arg("variation") = 0, py::arg("temperature") = sampling_defaults::kTemperature,
           py::arg("top_k") = sampling_defaults::kTopK, py::arg("top_p") = sampling_defaults::kTopP,
           "Settings and their limits as Model.generate's (SAMPLING_SETTINGS); variation v of "
           "seed s draws the stream Model.generate(seed=s) gives variation v.")
      .def("sample", &sampler_sample, py::arg("logits"), py::arg("allowed_begin") = 0,
           py::arg("allowed_end") = -1,
           "One token id drawn from a row of logits (float32), among the ids "
           "[allowed_begin, allowed_end) (-1: to the end); the stream moves on by one draw.");

  // The sliding-window rule (context_window.h), for the PyTorch scorers and the benchmarks.
  py::class_<ContextWindow>(m, "ContextWindow",
                            "Which frames a model's window holds when a dance is longer than "
                            "it, as the native sampler and scorer slide it.")
      .def(py::init<int, int, int, int>(), py::arg("block_size"), py::arg("prefix_length"),
           py::arg("tokens_per_frame"), py::arg("keep_frames") = 0,
           "block_size: the window in positions (a frame model: its prefix + block_frames, "
           "with one position a frame: tokens_per_frame 1); keep_frames as Model.score's (0: "
           "the default, three quarters of the whole frames that fit).")
      .def_property_readonly("max_whole_frames", &ContextWindow::max_whole_frames,
                             "The most whole frames before the predicted one that fit.")
      .def_property_readonly("keep_frames", &ContextWindow::keep_frames,
                             "The whole frames kept when the window slides.")
      .def(
          "windows",
          [](const ContextWindow& w, int frames) {
            if (frames < 0)
              throw Error("ContextWindow.windows: frames must be >= 0, got " +
                          std::to_string(frames));
            py::list out;
            for (const WindowSpan& s : window_spans(w, frames))
              out.append(py::make_tuple(s.first_frame, s.first_predicted, s.last_frame));
            return out;
          },
          py::arg("frames"),
          "The windows with which frames 0..frames-1 are predicted, in order, from a window "
          "that has not slid: (first_frame, first_predicted, last_frame), each holding the "
          "prefix and frames first_frame..last_frame and predicting "
          "first_predicted..last_frame.");
  m.def("kernel_instruction_set", &kernels::instruction_set,
        "The compiled kernel variant in use: 'avx512', 'avx2' or 'base' (DANCELM_KERNELS "
        "in the environment picks a lesser one).");

  m.def("kernel_linear_gflops", &kernel_linear_gflops, py::arg("rows"), py::arg("inputs"),
        py::arg("outputs"), py::arg("threads") = 1, py::arg("repeats") = 20,
        "GFLOP/s of the native matrix product at this shape and thread count (median of "
        "`repeats` calls): the ceiling the benchmarks print beside the sampler's speed.");

  py::class_<CancelToken>(m, "CancelToken",
                          "Cancels a running generate() or score() from any thread.")
      .def(py::init<>())
      .def("cancel", [](CancelToken& t) { t.flag->store(true); })
      .def("reset", [](CancelToken& t) { t.flag->store(false); })
      .def_property_readonly("cancelled", [](const CancelToken& t) { return t.flag->load(); });

  py::class_<Decoder>(m, "Decoder", "A KV cache on a model for raw forward passes.")
      .def("feed", &decoder_feed, py::arg("ids"),
           "Appends ids (batch, n) to every sequence; returns logits (batch, n, vocab).")
      .def("reset", [](Decoder& d) { d.cache.clear(); })
      .def_property_readonly("length", [](const Decoder& d) { return d.cache.length(); })
      .def_property_readonly("batch", [](const Decoder& d) { return d.cache.batch(); })
      .def_property_readonly("cache_bytes", [](const Decoder& d) { return d.cache.bytes(); })
      .def("set_threads", [](Decoder& d, int n) { d.cache.set_threads(n); }, py::arg("threads"));

  py::class_<Model, ModelPtr>(m, "Model", "A dance model file loaded for native sampling.")
      .def_static(
          "load",
          [](const std::string& path, const std::string& weights) {
            if (weights != "fp32" && weights != "bf16")
              throw Error("Model.load: weights must be 'fp32' (the reference) or 'bf16', got '" +
                          weights + "'");
            const auto precision =
                weights == "bf16" ? kernels::Precision::kBf16 : kernels::Precision::kFp32;
            py::gil_scoped_release release;
            return std::const_pointer_cast<Model>(Model::load(path, precision));
          },
          py::arg("path"), py::arg("weights") = "fp32",
          "Loads a model file; weights='bf16' rounds the matrices to bf16 (half the bytes "
          "per decoding step; fp32 is the reference).")
      .def_property_readonly("step_weight_bytes", &Model::step_weight_bytes)
      .def_property_readonly(
          "architecture",
          [](const Model& mo) { return std::string(architecture_name(mo.architecture())); })
      .def_property_readonly("path", &Model::path)
      .def_property_readonly("tokenizer", [](const Model& mo) { return mo.tokenizer(); })
      .def_property_readonly("window_frames", &Model::window_frames)
      .def_property_readonly("vocab_size", &Model::vocab_size)
      .def_property_readonly("block_size",
                             [](const Model& mo) {
                               // The window in positions: tokens for a flat GPT, prefix + frames
                               // for a frame model.
                               return mo.architecture() == Architecture::kFrame
                                          ? mo.frame_model().config().temporal_positions()
                                          : mo.transformer().config().block_size;
                             })
      .def_property_readonly("parameters", &Model::parameter_count)
      .def_property_readonly("weight_bytes", &Model::weight_bytes)
      .def("info", [](const Model& mo) { return json_loads(mo.info_json()); })
      .def(
          "decoder", [](const ModelPtr& mo, int batch) { return Decoder(mo, batch); },
          py::arg("batch") = 1)
      .def("generate", &model_generate, py::arg("frames"), py::arg("conditions") = py::none(),
           py::arg("prompt") = py::none(), py::arg("control") = py::none(),
           py::arg("control_joints") = std::vector<std::string>(),
           py::arg("seed") = sampling_defaults::kSeed,
           py::arg("variations") = sampling_defaults::kVariations,
           py::arg("temperature") = sampling_defaults::kTemperature,
           py::arg("top_k") = sampling_defaults::kTopK, py::arg("top_p") = sampling_defaults::kTopP,
           py::arg("progress") = py::none(), py::arg("cancel") = py::none(),
           py::arg("keep_frames") = 0, py::arg("threads") = 0, py::arg("return_tokens") = false,
           py::arg("guidance") = py::none(), py::arg("bpm") = 0.0, py::arg("first_beat") = 0.0,
           py::arg("beat_frames") = py::none(), py::arg("frame_bpm") = py::none(),
           py::arg("frame_phase") = py::none(), py::arg("feet_on_floor") = py::none(),
           py::arg("floor") = py::none(), py::arg("return_contact") = false,
           "Generates `frames` frames per variation; returns a list of Clips (and the token "
           "ids of each when return_tokens, then the contact step's report of each when "
           "return_contact: a dict with frames, planted_foot_frames, anchored_frames, "
           "held_foot_frames, mean_error, max_error (m), and per frame anchor, planted, "
           "error; empty when the step is off). feet_on_floor: the contact step (None: on "
           "where the model has contact channels; a flat GPT refuses True). floor: its floor's "
           "world height (None: the prompt's, or 0). progress(done, total) may return False to "
           "cancel; cancel is a CancelToken. Raises Cancelled when cancelled. Defaults and "
           "limits of the sampling settings: SAMPLING_SETTINGS. guidance (frame models): "
           "classifier-free guidance scale, None: the model file's recommended one "
           "(info()['sampling_defaults']), 1: none. Beats (models with beat inputs): bpm (0: "
           "none) and first_beat (a frame, 0 = the prompt's first), or beat_frames (beat "
           "times in frames), or frame_bpm and frame_phase per frame.")
      .def("score", &model_score, py::arg("clip"), py::arg("conditions") = py::none(),
           py::arg("cancel") = py::none(), py::arg("keep_frames") = 0, py::arg("threads") = 0,
           py::arg("first_joints") = std::vector<std::string>(), py::arg("bpm") = 0.0,
           py::arg("first_beat") = 0.0, py::arg("beat_frames") = py::none(),
           py::arg("frame_bpm") = py::none(), py::arg("frame_phase") = py::none(),
           "Bits/frame of a clip: a dict with bits_per_frame, bits_per_token, "
           "per_joint_bits_per_frame, separator_bits_per_frame, token_bits (array), ... "
           "first_joints (frame models): joints whose channels come first in each frame's "
           "order, as when they are controlled. Beats (models with beat inputs): as "
           "generate's, frame 0 the clip's first frame; frame_bpm / frame_phase as a corpus "
           "stores them.");
}

}  // namespace dancelm::python
