// Display names of conditioning values (docs/FORMAT.md, "Model file", metadata key
// `conditioning_labels`): group -> value -> {label, description}, so that a user interface
// can show "Salsa (CMU subjects 60/61)" for the token value `cmu_salsa`. The key is
// optional; values without an entry (and files without the key) are shown by their raw
// names. Parsed and checked when a model file is read.
#pragma once
#include <map>
#include <string>
#include <vector>

namespace dancelm {

struct ConditionLabel {
  std::string label;        // non-empty, what a list shows
  std::string description;  // may be empty, what a tooltip shows
  // The genre values this (dancer or music) value occurs with in the training data; empty:
  // not recorded. An AIST++ dancer or song has exactly one.
  std::vector<std::string> genres;
};

// group -> value -> label; only the values the file labels.
using ConditionLabels = std::map<std::string, std::map<std::string, ConditionLabel>>;

// Parses the JSON text of `conditioning_labels`. Every group must be one of `conditions`
// and every value one of that group's values; each entry is an object with a non-empty
// string "label", an optional string "description" and, for a dancer or music value, an
// optional list "genres" of genre values of the model. Other members are ignored (room for
// later fields). Throws dancelm::Error naming `what` (the file) and the field that is wrong.
ConditionLabels parse_condition_labels(
    const std::string& json_text, const std::map<std::string, std::vector<std::string>>& conditions,
    const std::string& what);

// The optional key of a model file's metadata: empty labels when it is absent.
ConditionLabels read_condition_labels(
    const std::map<std::string, std::string>& metadata,
    const std::map<std::string, std::vector<std::string>>& conditions, const std::string& what);

// JSON object text: {"genre": {"salsa": {"label": ..., "description": ...}}, ...}; "genres"
// only where recorded.
std::string condition_labels_json(const ConditionLabels& labels);

// Other spellings an animator may type for a conditioning value: AIST++'s own codes (genre
// `gKR` for `krump`, dancer `d04` for `aist_d04`). The one table; Python reads it as
// dancelm_native.CONDITION_ALIASES (group -> alias -> value).
const std::map<std::string, std::map<std::string, std::string>>& condition_aliases();

// The value of `values` that `typed` stands for: itself when it is one; else the one value
// equal to it ignoring case (`mbr1` for `mBR1`); else its alias (compared ignoring case)
// when that is one of `values`; else `typed` unchanged, for the caller to report unknown.
std::string resolve_condition_value(const std::string& group, const std::string& typed,
                                    const std::vector<std::string>& values);

// Warnings (not errors) for conditioning values asked for together that never occur
// together in the training data, from the labels' "genres": a dancer or song with a genre
// it was not trained with, or a dancer and a song of different genres. `conditions` as
// typed (resolved here against `vocabulary`); values the labels say nothing about pass.
std::vector<std::string> condition_combination_warnings(
    const ConditionLabels& labels,
    const std::map<std::string, std::vector<std::string>>& vocabulary,
    const std::map<std::string, std::string>& conditions);

}  // namespace dancelm
