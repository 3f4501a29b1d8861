// Shared by the model subcommands: the conditioning options --dancer --genre --music
// --source, read into the Conditions a model expects.
#pragma once
#include <set>
#include <string>

#include "args.h"
#include "tokenizer.h"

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

}  // namespace dancelm::cli
