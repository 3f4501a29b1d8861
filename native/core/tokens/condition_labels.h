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
};

// group -> value -> label; only the values the file labels.
using ConditionLabels = std::map<std::string, std::map<std::string, ConditionLabel>>;

// Parses the JSON text of `conditioning_labels`. Every group must be one of `conditions`
// and every value one of that group's values; each entry is an object with a non-empty
// string "label" and an optional string "description". Throws dancelm::Error naming
// `what` (the file) and the field that is wrong.
ConditionLabels parse_condition_labels(
    const std::string& json_text, const std::map<std::string, std::vector<std::string>>& conditions,
    const std::string& what);

// The optional key of a model file's metadata: empty labels when it is absent.
ConditionLabels read_condition_labels(
    const std::map<std::string, std::string>& metadata,
    const std::map<std::string, std::vector<std::string>>& conditions, const std::string& what);

// JSON object text: {"genre": {"salsa": {"label": ..., "description": ...}}, ...}.
std::string condition_labels_json(const ConditionLabels& labels);

}  // namespace dancelm
