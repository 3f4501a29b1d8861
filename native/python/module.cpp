// The Python module dancelm_native: runs every registered binder in order.
#include <algorithm>

#include "registry.h"

namespace dancelm::python {

std::vector<std::pair<int, Binder>>& binders() {
  static std::vector<std::pair<int, Binder>> all;
  return all;
}

}  // namespace dancelm::python

PYBIND11_MODULE(dancelm_native, m) {
  m.doc() = "dancelm native core: Clip, tokenizer, motion readers, model and sampler";
  auto all = dancelm::python::binders();
  std::stable_sort(all.begin(), all.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  for (const auto& entry : all) entry.second(m);
}
