// The binding files' entry points: each adds the classes and functions of one part of the
// native code to the module. module.cpp calls them in one explicit order.
#pragma once
#include <pybind11/pybind11.h>

namespace dancelm::python {

void bind_core(pybind11::module_& m);         // Clip, geometry, tokenizer (bind_core.cpp)
void bind_augment(pybind11::module_& m);      // mirror_clip (bind_augment.cpp)
void bind_contact(pybind11::module_& m);      // floor and foot contact (bind_contact.cpp)
void bind_bvh(pybind11::module_& m);          // BVH reading and writing (bind_bvh.cpp)
void bind_mapping(pybind11::module_& m);      // the mapping engine (bind_mapping.cpp)
void bind_retarget(pybind11::module_& m);     // retargeting (bind_retarget.cpp)
void bind_model(pybind11::module_& m);        // Model, sampling settings (bind_model.cpp)
void bind_frame_model(pybind11::module_& m);  // the frame model by hand (bind_frame_model.cpp)
void bind_audio(pybind11::module_& m);        // WAV, beats, tempo (bind_audio.cpp)

}  // namespace dancelm::python
