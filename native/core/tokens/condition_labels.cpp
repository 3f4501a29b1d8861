#include "condition_labels.h"

#include <algorithm>
#include <nlohmann/json.hpp>

#include "error.h"

namespace dancelm {

namespace {

const char* const kKey = "conditioning_labels";

std::string field_name(const std::string& group, const std::string& value = "",
                       const std::string& member = "") {
  std::string name = std::string(kKey) + "." + group;
  if (!value.empty()) name += "." + value;
  if (!member.empty()) name += "." + member;
  return name;
}

std::string joined(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

}  // namespace

ConditionLabels parse_condition_labels(
    const std::string& json_text, const std::map<std::string, std::vector<std::string>>& conditions,
    const std::string& what) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(json_text);
  } catch (const nlohmann::json::exception& e) {
    throw Error(what + ": metadata '" + kKey + "' is not valid JSON: " + e.what());
  }
  if (!j.is_object())
    throw Error(what + ": metadata '" + kKey +
                "' must be a JSON object: group -> value -> {\"label\", \"description\"}");
  ConditionLabels labels;
  for (const auto& [group, values] : j.items()) {
    auto known = conditions.find(group);
    if (known == conditions.end()) {
      std::vector<std::string> groups;
      for (const auto& g : conditions) groups.push_back(g.first);
      throw Error(what + ": " + field_name(group) + ": '" + group +
                  "' is not a conditioning group (expected one of " + joined(groups) + ")");
    }
    if (!values.is_object())
      throw Error(what + ": " + field_name(group) +
                  " must be an object mapping values to {\"label\", \"description\"}");
    auto& out = labels[group];
    for (const auto& [value, entry] : values.items()) {
      const auto& vocabulary = known->second;
      if (std::find(vocabulary.begin(), vocabulary.end(), value) == vocabulary.end())
        throw Error(what + ": " + field_name(group, value) + ": '" + value + "' is not a " + group +
                    " value of this model (its values: " + joined(vocabulary) + ")");
      if (!entry.is_object())
        throw Error(what + ": " + field_name(group, value) +
                    " must be an object {\"label\": ..., \"description\": ...}");
      ConditionLabel label;
      auto l = entry.find("label");
      if (l == entry.end() || !l->is_string() || l->get<std::string>().empty())
        throw Error(what + ": " + field_name(group, value, "label") +
                    " must be a non-empty string");
      label.label = l->get<std::string>();
      auto d = entry.find("description");
      if (d != entry.end()) {
        if (!d->is_string())
          throw Error(what + ": " + field_name(group, value, "description") + " must be a string");
        label.description = d->get<std::string>();
      }
      out[value] = label;
    }
  }
  return labels;
}

ConditionLabels read_condition_labels(
    const std::map<std::string, std::string>& metadata,
    const std::map<std::string, std::vector<std::string>>& conditions, const std::string& what) {
  auto it = metadata.find(kKey);
  if (it == metadata.end()) return {};
  return parse_condition_labels(it->second, conditions, what);
}

std::string condition_labels_json(const ConditionLabels& labels) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [group, values] : labels)
    for (const auto& [value, label] : values)
      j[group][value] = {{"label", label.label}, {"description", label.description}};
  return j.dump();
}

}  // namespace dancelm
