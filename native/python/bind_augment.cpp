// Binding of the data augmentation in native/core (mirror.h): mirror_clip and
// smpl_mirror_joints. Clips cross as the Clip class of bind_core.cpp.
#include <pybind11/stl.h>

#include "bindings.h"
#include "motion/mirror.h"

namespace dancelm::python {

namespace py = pybind11;

void bind_augment(py::module_& m) {
  m.def("mirror_clip", &mirror_clip, py::arg("clip"),
        "The clip mirrored left-right (x -> -x in SMPL's frame): each joint's motion moves to its "
        "left/right partner with its axis-angle (x, y, z) -> (x, -y, -z), the root translation "
        "(x, y, z) -> (-x, y, z). Mirroring twice gives the clip back exactly.");
  m.def("smpl_mirror_joints", &smpl_mirror_joints,
        "SMPL index of each joint's left-right partner, in SMPL order (the pelvis, spine, neck and "
        "head are their own).");
}

}  // namespace dancelm::python
