// Bindings of the core: Clip, rotations, skeleton, resampling, folding, tokenizer.
#include <pybind11/stl.h>

#include "base/error.h"
#include "bindings.h"
#include "numpy_convert.h"
#include "tokens/condition_labels.h"
#include "tokens/quantization_report.h"

namespace dancelm::python {

namespace {

py::array_t<double> clip_rotations(const Clip& c) {
  return vec3_array(c.rotations, {c.frames(), kSmplJointCount, 3});
}

std::vector<int> smpl_indices(const std::vector<std::string>& names) {
  std::vector<int> out;
  for (const auto& n : names) out.push_back(smpl_joint_index(n));
  return out;
}

py::array_t<double> joint_positions(const Clip& clip) {
  std::vector<Vec3> all;
  all.reserve(static_cast<size_t>(clip.frames()) * kSmplJointCount);
  for (int t = 0; t < clip.frames(); ++t) {
    const auto p = clip_joint_positions(clip, t);
    all.insert(all.end(), p.begin(), p.end());
  }
  return vec3_array(all, {clip.frames(), kSmplJointCount, 3});
}

py::array_t<double> matrix_array(const Mat3& m) {
  py::array_t<double> out({3, 3});
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) out.mutable_at(i, j) = m(i, j);
  return out;
}

Mat3 matrix_from(const DoubleArray& a) {
  if (a.ndim() != 2 || a.shape(0) != 3 || a.shape(1) != 3) throw Error("expected a 3x3 matrix");
  Mat3 m;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m(i, j) = a.at(i, j);
  return m;
}

Vec3 vec3_from(const DoubleArray& a, const char* field) {
  if (a.size() != 3) throw Error(std::string(field) + ": expected 3 values");
  return Vec3(a.data()[0], a.data()[1], a.data()[2]);
}

py::array_t<int> int_array(const std::vector<int>& ids, ssize_t rows = -1) {
  std::vector<ssize_t> shape =
      rows < 0 ? std::vector<ssize_t>{static_cast<ssize_t>(ids.size())}
               : std::vector<ssize_t>{
                     rows, static_cast<ssize_t>(ids.size() / std::max<ssize_t>(rows, 1))};
  if (rows == 0) shape = {0, 0};
  py::array_t<int> out(shape);
  std::copy(ids.begin(), ids.end(), out.mutable_data());
  return out;
}

void bind_clip(py::module_& m) {
  py::class_<Clip>(m, "Clip",
                   "Motion in SMPL space: fps, root translation (T,3) in metres, "
                   "local joint rotations (T,24,3) axis-angle in SMPL order.")
      .def(py::init(&make_clip), py::arg("fps"), py::arg("trans"), py::arg("rotations"))
      .def_static("at_rest", &Clip::at_rest, py::arg("frames"), py::arg("fps"))
      .def_readonly("fps", &Clip::fps)
      .def_property_readonly("frames", &Clip::frames)
      .def_property_readonly("trans",
                             [](const Clip& c) { return vec3_array(c.trans, {c.frames(), 3}); })
      .def_property_readonly("rotations", &clip_rotations)
      .def(
          "duration", [](const Clip& c) { return c.frames() / c.fps; }, "seconds")
      .def(
          "slice",
          [](const Clip& c, int start, int stop) {
            if (start < 0 || stop > c.frames() || start > stop)
              throw Error("Clip.slice: [" + std::to_string(start) + ", " + std::to_string(stop) +
                          ") is outside 0.." + std::to_string(c.frames()));
            Clip out;
            out.fps = c.fps;
            out.trans.assign(c.trans.begin() + start, c.trans.begin() + stop);
            out.rotations.assign(c.rotations.begin() + start * kSmplJointCount,
                                 c.rotations.begin() + stop * kSmplJointCount);
            return out;
          },
          py::arg("start"), py::arg("stop"))
      .def("resample", py::overload_cast<const Clip&, double, double>(&resample), py::arg("fps"),
           py::arg("start") = 0.0,
           "Resampled to fps; output frame k lies at input time start + k / fps (seconds), so "
           "start = p / clip.fps gives subsampling phase p")
      .def("joint_positions", &joint_positions, "world positions of the 24 joints, (T,24,3)")
      .def("__repr__", [](const Clip& c) {
        return "Clip(frames=" + std::to_string(c.frames()) + ", fps=" + std::to_string(c.fps) + ")";
      });
  m.def(
      "concatenate",
      [](const std::vector<Clip>& clips) {
        if (clips.empty()) throw Error("concatenate: no clips");
        Clip out;
        out.fps = clips[0].fps;
        for (const auto& c : clips) {
          if (std::abs(c.fps - out.fps) > 1e-9) throw Error("concatenate: clips differ in fps");
          out.trans.insert(out.trans.end(), c.trans.begin(), c.trans.end());
          out.rotations.insert(out.rotations.end(), c.rotations.begin(), c.rotations.end());
        }
        return out;
      },
      py::arg("clips"), "Joins clips of the same fps end to end.");
  m.def(
      "fold_joints",
      [](const Clip& c, const std::vector<std::string>& kept) {
        return fold_joints(c, smpl_indices(kept));
      },
      py::arg("clip"), py::arg("kept_joints"));
}

void bind_geometry(py::module_& m) {
  m.def("axis_angle_to_matrix", [](const DoubleArray& v) {
    return matrix_array(axis_angle_to_matrix(vec3_from(v, "axis_angle")));
  });
  m.def("matrix_to_axis_angle", [](const DoubleArray& r) {
    Vec3 v = matrix_to_axis_angle(matrix_from(r));
    return std::vector<double>{v.x(), v.y(), v.z()};
  });
  m.def(
      "euler_to_matrix",
      [](const DoubleArray& a, const std::string& order) {
        return matrix_array(euler_to_matrix(vec3_from(a, "angles"), order));
      },
      py::arg("angles"), py::arg("order"));
  m.def(
      "matrix_to_euler",
      [](const DoubleArray& r, const std::string& order) {
        Vec3 v = matrix_to_euler(matrix_from(r), order);
        return std::vector<double>{v.x(), v.y(), v.z()};
      },
      py::arg("matrix"), py::arg("order"));
  m.def("smpl_joint_names", [] { return smpl_skeleton().names; });
  m.def("smpl_parents", [] { return smpl_skeleton().parents; });
  m.def("smpl_offsets", [] { return vec3_array(smpl_skeleton().offsets, {kSmplJointCount, 3}); });
  m.def(
      "root_state_at",
      [](const Clip& c, int frame) {
        RootState s = root_state_at(c, frame);
        return std::vector<double>{s.heading, s.x, s.z};
      },
      py::arg("clip"), py::arg("frame"), "(heading, x, z) of the root at a frame");
}

void bind_tokenizer(py::module_& m) {
  m.def(
      "default_spec_json",
      [](const std::string& root_height, bool contact_channels) {
        return TokenizerSpec::default_spec(root_height, contact_channels).to_json();
      },
      py::arg("root_height") = kRootHeightAbsolute, py::arg("contact_channels") = false,
      "The default spec (ranges not fitted); root_height 'absolute' or 'floor', and whether "
      "the two contact channels come first.");
  m.def(
      "fit_spec",
      [](const std::string& base_json, const std::vector<Clip>& clips, double percentile) {
        return Tokenizer::fit(TokenizerSpec::from_json(base_json, "base spec"), clips, percentile)
            .to_json();
      },
      py::arg("base_spec_json"), py::arg("clips"), py::arg("percentile") = 0.1,
      "Fits each channel's range on clips (robust percentiles); returns the spec as JSON.");
  m.attr("TOKENIZER_FORMAT_VERSION") = kTokenizerFormatVersion;
  m.attr("MAX_BINS") = kMaxBins;
  // The facts Python code would otherwise copy: the conditioning groups in prefix order and
  // the channel naming of a spec (root channels, then joint.x/.y/.z).
  m.attr("CONDITION_GROUPS") = py::tuple(
      py::cast(std::vector<std::string>(kConditionGroups.begin(), kConditionGroups.end())));
  m.attr("CONDITION_ALIASES") = py::cast(condition_aliases());
  m.def("resolve_condition_value", &resolve_condition_value, py::arg("group"), py::arg("typed"),
        py::arg("values"),
        "The value of `values` that `typed` stands for (itself, another case, an alias such as "
        "AIST++'s gKR for krump), else `typed` unchanged.");
  m.def(
      "condition_combination_warnings",
      [](const py::object& labels, const std::map<std::string, std::vector<std::string>>& vocab,
         const std::map<std::string, std::string>& conditions) {
        const std::string text = py::str(py::module_::import("json").attr("dumps")(labels));
        return condition_combination_warnings(
            parse_condition_labels(text, vocab, "conditioning_labels"), vocab, conditions);
      },
      py::arg("labels"), py::arg("vocabulary"), py::arg("conditions"),
      "Warnings for conditioning values that never occur together in the training data "
      "(labels: a model's conditioning_labels; vocabulary: group -> values).");
  m.def("channel_names", &TokenizerSpec::channel_names, py::arg("joints"),
        py::arg("root_channels") = true, py::arg("contact_channels") = false,
        "The channel names a spec with these joints has: contact.* (when contact_channels), "
        "root.* (when root_channels), then joint.x/.y/.z.");

  py::class_<Tokenizer>(m, "Tokenizer")
      .def(py::init([](const py::object& spec_json) {
             return Tokenizer(spec_json.is_none()
                                  ? TokenizerSpec::default_spec()
                                  : TokenizerSpec::from_json(py::str(spec_json), "tokenizer spec"));
           }),
           py::arg("spec_json") = py::none())
      .def("spec_json", [](const Tokenizer& t) { return t.spec().to_json(); })
      .def_property_readonly("fps", [](const Tokenizer& t) { return t.spec().fps; })
      .def_property_readonly("bins", &Tokenizer::bins)
      .def_property_readonly("channels", &Tokenizer::channels)
      .def_property_readonly("tokens_per_frame", &Tokenizer::tokens_per_frame)
      .def_property_readonly("vocab_size", &Tokenizer::vocab_size)
      .def_property_readonly("sep_id", &Tokenizer::sep_id)
      .def_property_readonly("bos_id", &Tokenizer::bos_id)
      .def_property_readonly("prefix_length", &Tokenizer::prefix_length)
      .def_property_readonly("joints", [](const Tokenizer& t) { return t.spec().joints; })
      .def_property_readonly("root_height", [](const Tokenizer& t) { return t.spec().root_height; })
      .def_property_readonly("contact_channels",
                             [](const Tokenizer& t) { return t.spec().contact_channels; })
      .def_property_readonly("spec_version", [](const Tokenizer& t) { return t.spec().version(); })
      .def_property_readonly("channel_names",
                             [](const Tokenizer& t) {
                               std::vector<std::string> names;
                               for (const auto& c : t.spec().channels) names.push_back(c.name);
                               return names;
                             })
      .def_property_readonly("conditions", [](const Tokenizer& t) { return t.spec().conditions; })
      .def("condition_id", &Tokenizer::condition_id, py::arg("group"), py::arg("value"))
      .def("token_name", &Tokenizer::token_name, py::arg("id"))
      .def(
          "prefix",
          [](const Tokenizer& t, const py::object& c) {
            return int_array(t.prefix(conditions_from(c)));
          },
          py::arg("conditions") = py::none())
      .def("joint_channels", &Tokenizer::joint_channels, py::arg("joint"))
      .def(
          "channel_values",
          [](const Tokenizer& t, const Clip& c) {
            std::vector<double> v = t.channel_values(c);
            py::array_t<double> out({static_cast<ssize_t>(v.size() / t.channels()),
                                     static_cast<ssize_t>(t.channels())});
            std::copy(v.begin(), v.end(), out.mutable_data());
            return out;
          },
          py::arg("clip"), "(T, channels) values at the spec's fps, before binning")
      .def(
          "clip_from_channels",
          [](const Tokenizer& t, const DoubleArray& values, const py::object& start) {
            return t.clip_from_channels(
                std::vector<double>(values.data(), values.data() + values.size()),
                root_state_from(start));
          },
          py::arg("values"), py::arg("start") = py::none())
      .def(
          "encode_frames",
          [](const Tokenizer& t, const Clip& c) {
            std::vector<int> ids = t.encode_frames(c);
            return int_array(ids, static_cast<ssize_t>(ids.size() / t.channels()));
          },
          py::arg("clip"), "(T, channels) bin ids")
      .def(
          "encode",
          [](const Tokenizer& t, const Clip& c, const py::object& cond) {
            return int_array(t.encode(c, conditions_from(cond)));
          },
          py::arg("clip"), py::arg("conditions") = py::none())
      .def(
          "decode",
          [](const Tokenizer& t, const IntArray& ids, const py::object& start) {
            return t.decode(int_list(ids, "ids"), root_state_from(start));
          },
          py::arg("ids"), py::arg("start") = py::none(),
          "Clip from ids; start = (heading, x, z[, floor]) of the frame before the first one")
      .def(
          "decode_contacts",
          [](const Tokenizer& t, const IntArray& ids) {
            std::vector<int> labels = t.decode_contacts(int_list(ids, "ids"));
            return int_array(labels, static_cast<ssize_t>(labels.size() / kContactChannels));
          },
          py::arg("ids"), "(T, 2) contact labels (left, right) of a sequence's frames")
      .def("floor", &Tokenizer::floor_height, py::arg("clip"),
           "The clip's floor (metres) at the spec's fps; 0 with root_height 'absolute'")
      .def(
          "start_state",
          [](const Tokenizer& t, const Clip& c, int frame) {
            RootState s = t.start_state(c, frame);
            return std::vector<double>{s.heading, s.x, s.z, s.floor};
          },
          py::arg("clip"), py::arg("frame"),
          "(heading, x, z, floor) to decode from: the root at a frame, on the clip's floor")
      .def("decode_conditions",
           [](const Tokenizer& t, const IntArray& ids) {
             return t.decode_conditions(int_list(ids, "ids"));
           })
      .def("to_text",
           [](const Tokenizer& t, const IntArray& ids) { return t.to_text(int_list(ids, "ids")); })
      .def("from_text",
           [](const Tokenizer& t, const std::string& s) { return int_array(t.from_text(s)); })
      .def(
          "quantization_report",
          [](const Tokenizer& t, const Clip& c) {
            return json_loads(t.quantization_report(c).to_json());
          },
          py::arg("clip"));
}

}  // namespace

void bind_core(py::module_& m) {
  bind_clip(m);
  bind_geometry(m);
  bind_tokenizer(m);
}

}  // namespace dancelm::python
