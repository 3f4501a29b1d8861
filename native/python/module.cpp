// The Python module dancelm_native: every binding file's part, in one explicit order.
#include "bindings.h"

PYBIND11_MODULE(dancelm_native, m) {
  m.doc() = "dancelm native core: Clip, tokenizer, motion readers, model and sampler";
  namespace python = dancelm::python;
  // A type is bound before the functions that take or return it, so that their default
  // arguments and signatures name it: the Clip and the tokenizer first, the model after them.
  python::bind_core(m);
  python::bind_augment(m);
  python::bind_contact(m);
  python::bind_bvh(m);
  python::bind_mapping(m);
  python::bind_retarget(m);
  python::bind_model(m);
  python::bind_frame_model(m);
  python::bind_audio(m);
}
