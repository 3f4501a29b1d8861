// Bindings of the frame-level model's pieces, for parity tests against the PyTorch reference
// and for benchmarks: Model.frame_decoder(batch) gives a FrameDecoder with its own temporal
// cache; rows are decoded either position by position (the sampling path) or all at once
// (the scoring path). The GIL is released while native code runs.
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <memory>

#include "base/error.h"
#include "bindings.h"
#include "model/model.h"
#include "numpy_convert.h"

namespace dancelm::python {

namespace {

using ModelPtr = std::shared_ptr<Model>;
using FloatArray = py::array_t<float, py::array::c_style | py::array::forcecast>;

struct FrameDecoder {
  ModelPtr model;
  KVCache cache;
  std::vector<float> cond;  // the condition embedding of the prefixes fed (frame_conditions)
  FrameDecoder(ModelPtr m, int batch)
      : model(std::move(m)), cache(model->frame_model().new_temporal_cache(batch)) {}
  const FrameModel& net() const { return model->frame_model(); }
};

// Optional (shape...) float features, or an empty vector for None.
std::vector<float> features_of(const py::object& a, std::vector<ssize_t> shape, const char* field);

void check_shape(const py::array& a, std::vector<ssize_t> shape, const char* field) {
  bool ok = a.ndim() == static_cast<ssize_t>(shape.size());
  for (size_t i = 0; ok && i < shape.size(); ++i) ok = a.shape(i) == shape[i];
  if (!ok) {
    std::string want;
    for (auto s : shape) want += (want.empty() ? "" : ", ") + std::to_string(s);
    throw Error(std::string("FrameDecoder: ") + field + " must have shape (" + want + ")");
  }
}

std::vector<float> features_of(const py::object& a, std::vector<ssize_t> shape, const char* field) {
  if (a.is_none()) return {};
  const FloatArray f = a.cast<FloatArray>();
  check_shape(f, shape, field);
  return std::vector<float>(f.data(), f.data() + f.size());
}

py::array_t<float> feed_prefix(FrameDecoder& d, const IntArray& ids, const py::object& beat) {
  const int B = d.cache.batch(), P = d.net().config().prefix, D = d.net().config().n_embd;
  check_shape(ids, {B, P}, "ids");
  // The beat of the first frame reaches the last prefix position, which predicts it.
  const std::vector<float> last = features_of(beat, {B, kBeatFeatures}, "beat");
  std::vector<float> beats;
  if (!last.empty()) {
    beats.assign(static_cast<size_t>(B) * P * kBeatFeatures, 0.0f);
    for (int s = 0; s < B; ++s)
      std::copy(last.begin() + static_cast<long>(s) * kBeatFeatures,
                last.begin() + static_cast<long>(s + 1) * kBeatFeatures,
                beats.begin() + (static_cast<long>(s) * P + P - 1) * kBeatFeatures);
  }
  py::array_t<float> out({static_cast<ssize_t>(B), static_cast<ssize_t>(D)});
  {
    py::gil_scoped_release release;
    d.cond.resize(static_cast<size_t>(B) * D);
    d.net().condition_embedding(ids.data(), B, d.cond.data());
    TemporalExtras extras;
    extras.beats = beats.empty() ? nullptr : beats.data();
    d.net().temporal_tokens(d.cache, ids.data(), P, out.mutable_data(), true, extras);
  }
  return out;
}

py::array_t<float> feed_frames(FrameDecoder& d, const IntArray& bins, const py::object& beats) {
  const FrameConfig& c = d.net().config();
  const int B = d.cache.batch();
  if (bins.ndim() != 3) throw Error("FrameDecoder: bins must have shape (batch, frames, channels)");
  const int n = static_cast<int>(bins.shape(1));
  check_shape(bins, {B, n, c.channels}, "bins");
  const std::vector<float> f = features_of(beats, {B, n, kBeatFeatures}, "beats");
  py::array_t<float> out(
      {static_cast<ssize_t>(B), static_cast<ssize_t>(n), static_cast<ssize_t>(c.n_embd)});
  {
    py::gil_scoped_release release;
    TemporalExtras extras;
    extras.cond = d.cond.empty() ? nullptr : d.cond.data();
    extras.beats = f.empty() ? nullptr : f.data();
    d.net().temporal_frames(d.cache, bins.data(), n, out.mutable_data(), false, extras);
  }
  return out;
}

// Rows of one frame each: context, history (rows, A, C) with `has` per row, bins (rows, C).
struct RowInputs {
  int rows;
  std::vector<int> history;
  std::vector<bool> has;
};

RowInputs row_inputs(const FrameModel& net, const FloatArray& ctx, const py::object& history,
                     const py::object& has, const IntArray& bins) {
  const FrameConfig& c = net.config();
  if (ctx.ndim() != 2) throw Error("FrameDecoder: ctx must have shape (rows, n_embd)");
  RowInputs in{static_cast<int>(ctx.shape(0)), {}, {}};
  check_shape(ctx, {in.rows, c.n_embd}, "ctx");
  check_shape(bins, {in.rows, c.channels}, "bins");
  in.has.assign(in.rows, false);
  if (!history.is_none() && c.linear_frames > 0) {
    const IntArray h = history.cast<IntArray>();
    check_shape(h, {in.rows, c.linear_frames, c.channels}, "history");
    in.history.assign(h.data(), h.data() + h.size());
    const std::vector<bool> flags = has.cast<std::vector<bool>>();
    if (static_cast<int>(flags.size()) != in.rows)
      throw Error("FrameDecoder: has_history needs one flag per row");
    in.has = flags;
  }
  return in;
}

// Teacher-forced, position by position (the sampling path): (rows, C, bins) log-probs of
// every channel, canonical order.
py::array_t<double> decode_steps(FrameDecoder& d, const FloatArray& ctx, const py::object& history,
                                 const py::object& has, const std::vector<int>& order,
                                 const IntArray& bins) {
  const FrameConfig& c = d.net().config();
  RowInputs in = row_inputs(d.net(), ctx, history, has, bins);
  py::array_t<double> out({static_cast<ssize_t>(in.rows), static_cast<ssize_t>(c.channels),
                           static_cast<ssize_t>(c.bins)});
  {
    py::gil_scoped_release release;
    DecodeRows rows(d.net(), in.rows, order);
    rows.set_threads(d.cache.threads());
    rows.begin(ctx.data(), in.history.empty() ? nullptr : in.history.data(), &in.has);
    std::vector<double> lp(static_cast<size_t>(in.rows) * c.bins);
    for (int p = 0; p < c.channels; ++p) {
      rows.feed(p, lp.data());
      const int ch = order[p];
      for (int r = 0; r < in.rows; ++r) {
        std::copy(lp.begin() + static_cast<long>(r) * c.bins,
                  lp.begin() + static_cast<long>(r + 1) * c.bins,
                  out.mutable_data() + (static_cast<size_t>(r) * c.channels + ch) * c.bins);
        rows.set_bin(r, ch, bins.data()[static_cast<size_t>(r) * c.channels + ch]);
      }
    }
  }
  return out;
}

// Every position at once (the scoring path): (rows, C) log p of each known bin.
py::array_t<double> score_rows(FrameDecoder& d, const FloatArray& ctx, const py::object& history,
                               const py::object& has, const std::vector<int>& order,
                               const IntArray& bins) {
  const FrameConfig& c = d.net().config();
  RowInputs in = row_inputs(d.net(), ctx, history, has, bins);
  py::array_t<double> out({static_cast<ssize_t>(in.rows), static_cast<ssize_t>(c.channels)});
  {
    py::gil_scoped_release release;
    DecodeRows rows(d.net(), in.rows, order);
    rows.set_threads(d.cache.threads());
    rows.begin(ctx.data(), in.history.empty() ? nullptr : in.history.data(), &in.has);
    for (int r = 0; r < in.rows; ++r)
      for (int ch = 0; ch < c.channels; ++ch)
        rows.set_bin(r, ch, bins.data()[static_cast<size_t>(r) * c.channels + ch]);
    rows.score_all(out.mutable_data());
  }
  return out;
}

}  // namespace

void bind_frame_model(py::module_& m) {
  py::class_<FrameDecoder>(m, "FrameDecoder",
                           "The frame model's temporal cache and channel decoder, by hand.")
      .def("feed_prefix", &feed_prefix, py::arg("ids"), py::arg("beat") = py::none(),
           "(batch, prefix) ids -> (batch, n_embd): the context that predicts the first frame; "
           "beat: (batch, 4) beat features of that frame (beat_inputs models)")
      .def("feed_frames", &feed_frames, py::arg("bins"), py::arg("beats") = py::none(),
           "(batch, n, channels) bins -> (batch, n, n_embd): the context after each frame; "
           "beats: (batch, n, 4) beat features of the frame each one predicts")
      .def("decode_steps", &decode_steps, py::arg("ctx"), py::arg("history"),
           py::arg("has_history"), py::arg("order"), py::arg("bins"),
           "Teacher-forced decoding position by position: (rows, channels, bins) log-probs")
      .def("score_rows", &score_rows, py::arg("ctx"), py::arg("history"), py::arg("has_history"),
           py::arg("order"), py::arg("bins"),
           "All positions at once: (rows, channels) log p of the given bins")
      .def("reset",
           [](FrameDecoder& d) {
             d.cache.clear();
             d.cond.clear();
           })
      .def(
          "set_threads", [](FrameDecoder& d, int n) { d.cache.set_threads(n); }, py::arg("threads"))
      .def_property_readonly("length", [](const FrameDecoder& d) { return d.cache.length(); });
  // Model.frame_decoder, added to the Model class bound in bind_model.cpp.
  py::object model_class = m.attr("Model");
  model_class.attr("frame_decoder") = py::cpp_function(
      [](const ModelPtr& mo, int batch) { return FrameDecoder(mo, batch); },
      py::is_method(model_class), py::arg("batch") = 1,
      "A FrameDecoder on a frame-level model (raw forward passes, for tests and benchmarks).");
}

}  // namespace dancelm::python
