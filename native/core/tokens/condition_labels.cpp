#include "tokens/condition_labels.h"

#include <algorithm>
#include <cctype>
#include <nlohmann/json.hpp>
#include <set>

#include "base/error.h"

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

bool contains(const std::vector<std::string>& values, const std::string& v) {
  return std::find(values.begin(), values.end(), v) != values.end();
}

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// The groups whose values may record "genres" (a genre value itself has none).
bool may_have_genres(const std::string& group) { return group == "dancer" || group == "music"; }

std::vector<std::string> parse_genres(
    const nlohmann::json& entry, const std::string& group, const std::string& value,
    const std::map<std::string, std::vector<std::string>>& conditions, const std::string& what) {
  auto g = entry.find("genres");
  if (g == entry.end()) return {};
  const std::string field = field_name(group, value, "genres");
  if (!may_have_genres(group))
    throw Error(what + ": " + field + ": only dancer and music values record genres");
  if (!g->is_array()) throw Error(what + ": " + field + " must be a list of genre values");
  auto known = conditions.find("genre");
  std::vector<std::string> out;
  for (const auto& item : *g) {
    if (!item.is_string()) throw Error(what + ": " + field + " must be a list of genre values");
    const std::string genre = item.get<std::string>();
    if (known == conditions.end() || !contains(known->second, genre))
      throw Error(what + ": " + field + ": '" + genre + "' is not a genre value of this model");
    out.push_back(genre);
  }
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
      label.genres = parse_genres(entry, group, value, conditions, what);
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
    for (const auto& [value, label] : values) {
      j[group][value] = {{"label", label.label}, {"description", label.description}};
      if (!label.genres.empty()) j[group][value]["genres"] = label.genres;
    }
  return j.dump();
}

const std::map<std::string, std::map<std::string, std::string>>& condition_aliases() {
  static const auto table = [] {
    // AIST++'s genre codes (its file names: gBR_sBM_cAll_d04_mBR1_ch01) and dancer ids.
    std::map<std::string, std::map<std::string, std::string>> t;
    t["genre"] = {{"gBR", "break"},       {"gHO", "house"},         {"gJB", "ballet_jazz"},
                  {"gJS", "street_jazz"}, {"gKR", "krump"},         {"gLH", "la_hiphop"},
                  {"gLO", "lock"},        {"gMH", "middle_hiphop"}, {"gPO", "pop"},
                  {"gWA", "waack"}};
    for (int d = 1; d <= 30; ++d) {
      const std::string id = (d < 10 ? "d0" : "d") + std::to_string(d);
      t["dancer"][id] = "aist_" + id;
    }
    return t;
  }();
  return table;
}

std::string resolve_condition_value(const std::string& group, const std::string& typed,
                                    const std::vector<std::string>& values) {
  if (contains(values, typed)) return typed;
  const std::string key = lower(typed);
  std::vector<std::string> same;
  for (const auto& v : values)
    if (lower(v) == key) same.push_back(v);
  if (same.size() == 1) return same[0];
  auto table = condition_aliases().find(group);
  if (table != condition_aliases().end())
    for (const auto& [alias, value] : table->second)
      if (lower(alias) == key && contains(values, value)) return value;
  return typed;
}

std::vector<std::string> condition_combination_warnings(
    const ConditionLabels& labels,
    const std::map<std::string, std::vector<std::string>>& vocabulary,
    const std::map<std::string, std::string>& conditions) {
  auto chosen = [&](const std::string& group) -> std::string {
    auto c = conditions.find(group);
    auto v = vocabulary.find(group);
    if (c == conditions.end() || v == vocabulary.end()) return "none";
    return resolve_condition_value(group, c->second, v->second);
  };
  auto genres_of = [&](const std::string& group, const std::string& value) {
    auto g = labels.find(group);
    if (g == labels.end()) return std::vector<std::string>{};
    auto e = g->second.find(value);
    return e == g->second.end() ? std::vector<std::string>{} : e->second.genres;
  };
  std::vector<std::string> warnings;
  const std::string genre = chosen("genre");
  std::map<std::string, std::pair<std::string, std::vector<std::string>>> known;
  for (const char* group : {"dancer", "music"}) {
    const std::string value = chosen(group);
    if (value == "none") continue;
    const auto genres = genres_of(group, value);
    if (genres.empty()) continue;
    known[group] = {value, genres};
    if (genre != "none" && !contains(genres, genre))
      warnings.push_back(std::string(group) + " " + value + " is trained with genre " +
                         joined(genres) + " only, not " + genre);
  }
  if (known.count("dancer") && known.count("music")) {
    const auto& [dancer, dancer_genres] = known["dancer"];
    const auto& [music, music_genres] = known["music"];
    const std::set<std::string> a(dancer_genres.begin(), dancer_genres.end());
    const bool shared = std::any_of(music_genres.begin(), music_genres.end(),
                                    [&](const std::string& g) { return a.count(g) > 0; });
    if (!shared)
      warnings.push_back("dancer " + dancer + " (" + joined(dancer_genres) + ") and music " +
                         music + " (" + joined(music_genres) + ") never occur together");
  }
  return warnings;
}

}  // namespace dancelm
