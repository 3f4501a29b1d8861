// Shared by the model subcommands: the conditioning options --dancer --genre --music
// --source, read into the Conditions a model expects.
#pragma once
#include <cstdio>
#include <set>
#include <string>

#include "args.h"
#include "model/model.h"
#include "tokens/condition_labels.h"
#include "tokens/tokenizer.h"

namespace dancelm::cli {

inline const std::set<std::string>& condition_options() {
  static const std::set<std::string> names(kConditionGroups.begin(), kConditionGroups.end());
  return names;
}

inline Conditions conditions_from_args(const Args& args) {
  Conditions c;
  for (const auto& group : condition_options())
    if (args.has(group)) c[group] = args.get(group);
  return c;
}

// Prints a warning line for each combination of values the model never saw together (a
// Break dancer asked for Krump): the animator may mean it, so it is not an error.
inline void warn_condition_combinations(const Model& model, const Conditions& conditions) {
  for (const auto& w : condition_combination_warnings(
           model.conditioning_labels(), model.tokenizer().spec().conditions, conditions))
    std::fprintf(stderr, "warning: %s\n", w.c_str());
}

}  // namespace dancelm::cli
