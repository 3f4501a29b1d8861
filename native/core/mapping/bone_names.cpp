// Bone names as words, sides and body parts (see bone_names.h).
//
// A name is split at a namespace (the text before the last ':' or '|'), at separators (space,
// '_', '.', '-'), at digits and at camelCase boundaries ("LHipJoint" -> l, hip, joint). The
// side is a word (l, r, left, right) or a letter glued before a body word (CMU ASF's lhumerus,
// Daz's lShldr). The part is looked up in the remaining words joined together, so compounds
// split by an exporter still match ("Up"+"Leg", "upper_arm"); the table is checked in order,
// compounds and the more specific words first ("forearm" before "arm", "upleg" before "leg",
// finger words before "hand").
#include "mapping/bone_names.h"

#include <algorithm>
#include <cctype>
#include <map>
#include <utility>

namespace dancelm {
namespace {

struct PartWord {
  const char* word;
  BodyPart part;
};

// Checked in this order against the joined words (see the notes at the top).
const PartWord kPartWords[] = {
    {"armature", BodyPart::kRoot},     {"root", BodyPart::kRoot},
    {"world", BodyPart::kRoot},        {"master", BodyPart::kRoot},
    {"reference", BodyPart::kRoot},    {"trajectory", BodyPart::kRoot},
    {"finger", BodyPart::kFinger},     {"thumb", BodyPart::kFinger},
    {"index", BodyPart::kFinger},      {"middle", BodyPart::kFinger},
    {"ring", BodyPart::kFinger},       {"pinky", BodyPart::kFinger},
    {"pinkie", BodyPart::kFinger},     {"little", BodyPart::kFinger},
    {"carpal", BodyPart::kFinger},     {"palm", BodyPart::kFinger},
    {"mid", BodyPart::kFinger},        {"toe", BodyPart::kToe},
    {"ball", BodyPart::kToe},          {"metatarsal", BodyPart::kToe},
    {"foot", BodyPart::kFoot},         {"feet", BodyPart::kFoot},
    {"ankle", BodyPart::kFoot},        {"upleg", BodyPart::kThigh},
    {"upperleg", BodyPart::kThigh},    {"thigh", BodyPart::kThigh},
    {"femur", BodyPart::kThigh},       {"lowerleg", BodyPart::kShin},
    {"loleg", BodyPart::kShin},        {"shin", BodyPart::kShin},
    {"calf", BodyPart::kShin},         {"knee", BodyPart::kShin},
    {"tibia", BodyPart::kShin},        {"shank", BodyPart::kShin},
    {"hand", BodyPart::kHand},         {"wrist", BodyPart::kHand},
    {"forearm", BodyPart::kForearm},   {"lowerarm", BodyPart::kForearm},
    {"loarm", BodyPart::kForearm},     {"elbow", BodyPart::kForearm},
    {"radius", BodyPart::kForearm},    {"ulna", BodyPart::kForearm},
    {"upperarm", BodyPart::kUpperArm}, {"uparm", BodyPart::kUpperArm},
    {"humerus", BodyPart::kUpperArm},  {"shldr", BodyPart::kUpperArm},
    {"shoulder", BodyPart::kShoulder}, {"collar", BodyPart::kCollar},
    {"clavicle", BodyPart::kCollar},   {"scapula", BodyPart::kCollar},
    {"leg", BodyPart::kShin},          {"arm", BodyPart::kUpperArm},
    {"head", BodyPart::kHead},         {"neck", BodyPart::kNeck},
    {"spine", BodyPart::kSpine},       {"chest", BodyPart::kSpine},
    {"torso", BodyPart::kSpine},       {"abdomen", BodyPart::kSpine},
    {"back", BodyPart::kSpine},        {"waist", BodyPart::kSpine},
    {"thorax", BodyPart::kSpine},      {"belly", BodyPart::kSpine},
    {"stomach", BodyPart::kSpine},     {"ribcage", BodyPart::kSpine},
    {"hips", BodyPart::kHips},         {"pelvis", BodyPart::kHips},
    {"hip", BodyPart::kHips},  // with a side: the thigh (CMU's LeftHip, LHipJoint)
};

// Words that mark a bone as a twist or roll bone of the bone above it.
const char* const kTwistWords[] = {"twist", "roll", "rollbone", "twistbone"};
// Words that mark a bone as no part of the body's chains: IK and control bones, ends, face
// and secondary bones, props.
const char* const kHelperWords[] = {
    "ik",     "pole",   "target", "tgt",    "ctrl",   "ctl",        "control", "mch",   "end",
    "nub",    "tip",    "top",    "site",   "null",   "helper",     "aux",     "eye",   "eyes",
    "jaw",    "tongue", "teeth",  "hair",   "breast", "cheek",      "lip",     "lips",  "brow",
    "eyelid", "nose",   "ear",    "weapon", "prop",   "socket",     "attach",  "pivot", "vb",
    "sec",    "adj",    "jiggle", "spring", "dyn",    "corrective", "bust",    "skirt", "tail"};
// Prefix words of rig families and exporters, dropped before a name is read.
const char* const kPrefixWords[] = {"mixamorig", "j", "bip", "def", "org", "cc", "base", "jnt",
                                    "sk",        "b", "bn",  "rig", "c",   "x",  "m"};

bool is_one_of(const std::string& word, const char* const* list, size_t n) {
  for (size_t k = 0; k < n; ++k)
    if (word == list[k]) return true;
  return false;
}

template <size_t N>
bool in(const std::string& word, const char* const (&list)[N]) {
  return is_one_of(word, list, N);
}

bool is_digits(const std::string& word) {
  return !word.empty() && std::all_of(word.begin(), word.end(),
                                      [](unsigned char c) { return std::isdigit(c) != 0; });
}

BodyPart part_of(const std::string& joined) {
  for (const auto& entry : kPartWords)
    if (joined.find(entry.word) != std::string::npos) return entry.part;
  return BodyPart::kNone;
}

bool starts_with_body_word(const std::string& text) {
  for (const auto& entry : kPartWords)
    if (entry.part != BodyPart::kRoot && text.rfind(entry.word, 0) == 0) return true;
  return false;
}

Side side_word(const std::string& word) {
  if (word == "l" || word == "left" || word == "lft") return Side::kLeft;
  if (word == "r" || word == "right" || word == "rgt") return Side::kRight;
  return Side::kNone;
}

}  // namespace

const char* body_part_name(BodyPart part) {
  switch (part) {
    case BodyPart::kNone:
      return "none";
    case BodyPart::kRoot:
      return "root";
    case BodyPart::kHips:
      return "hips";
    case BodyPart::kSpine:
      return "spine";
    case BodyPart::kNeck:
      return "neck";
    case BodyPart::kHead:
      return "head";
    case BodyPart::kCollar:
      return "collar";
    case BodyPart::kShoulder:
      return "shoulder";
    case BodyPart::kUpperArm:
      return "upper arm";
    case BodyPart::kForearm:
      return "forearm";
    case BodyPart::kHand:
      return "hand";
    case BodyPart::kFinger:
      return "finger";
    case BodyPart::kThigh:
      return "thigh";
    case BodyPart::kShin:
      return "shin";
    case BodyPart::kFoot:
      return "foot";
    case BodyPart::kToe:
      return "toe";
  }
  return "none";
}

std::vector<std::string> name_words(const std::string& name) {
  size_t start = 0;
  for (size_t k = 0; k < name.size(); ++k)
    if (name[k] == ':' || name[k] == '|') start = k + 1;
  std::vector<std::string> words;
  std::string word;
  auto flush = [&] {
    if (!word.empty()) words.push_back(word);
    word.clear();
  };
  for (size_t k = start; k < name.size(); ++k) {
    const unsigned char c = static_cast<unsigned char>(name[k]);
    if (!std::isalnum(c)) {
      flush();
      continue;
    }
    const bool digit = std::isdigit(c) != 0;
    const bool upper = std::isupper(c) != 0;
    if (!word.empty()) {
      const unsigned char prev = static_cast<unsigned char>(name[k - 1]);
      const bool prev_digit = std::isdigit(prev) != 0;
      const bool prev_upper = std::isupper(prev) != 0;
      const bool next_lower =
          k + 1 < name.size() && std::islower(static_cast<unsigned char>(name[k + 1])) != 0;
      // Boundaries: letter <-> digit, lower -> Upper, and the last capital of a run that
      // starts a word ("LHip" -> L, Hip).
      if (digit != prev_digit || (upper && !prev_upper && !prev_digit) ||
          (upper && prev_upper && next_lower))
        flush();
    }
    word.push_back(static_cast<char>(std::tolower(c)));
  }
  flush();
  return words;
}

BoneName analyse_bone_name(const std::string& name, const std::string& common_first) {
  BoneName out;
  std::vector<std::string> words = name_words(name);
  size_t first = 0;
  if (!common_first.empty() && words.size() > 1 && words[0] == common_first) first = 1;
  // Drop the rig family's prefix words (a run of them at the start: "J_Bip_C_Hips").
  while (first + 1 < words.size() && in(words[first], kPrefixWords)) ++first;
  std::string joined;
  for (size_t k = first; k < words.size(); ++k) {
    std::string w = words[k];
    if (is_digits(w)) continue;
    const Side side = side_word(w);
    if (side != Side::kNone) {
      if (out.side == Side::kNone) out.side = side;
      continue;
    }
    // A side word glued to a body word: leftarm, lhumerus (camelCase splits lShin).
    for (const char* glued : {"left", "right"}) {
      const std::string g = glued;
      if (w.size() > g.size() + 2 && w.rfind(g, 0) == 0 &&
          starts_with_body_word(w.substr(g.size()))) {
        if (out.side == Side::kNone) out.side = g == "left" ? Side::kLeft : Side::kRight;
        w = w.substr(g.size());
      }
    }
    if (w.size() >= 4 && (w[0] == 'l' || w[0] == 'r') && !starts_with_body_word(w) &&
        starts_with_body_word(w.substr(1))) {
      if (out.side == Side::kNone) out.side = w[0] == 'l' ? Side::kLeft : Side::kRight;
      w = w.substr(1);
    }
    if (in(w, kTwistWords)) out.twist = true;
    if (in(w, kHelperWords)) out.helper = true;
    out.words.push_back(w);
    joined += w;
  }
  out.part = part_of(joined);
  if (out.part == BodyPart::kHips && out.side != Side::kNone) out.part = BodyPart::kThigh;
  if (out.part == BodyPart::kRoot && out.side != Side::kNone) out.part = BodyPart::kNone;
  return out;
}

std::string common_first_word(const std::vector<std::string>& names) {
  if (names.size() < 4) return "";
  std::map<std::string, size_t> counts;
  for (const auto& name : names) {
    const auto words = name_words(name);
    if (words.size() > 1) ++counts[words[0]];
  }
  for (const auto& [word, count] : counts) {
    if (count * 10 < names.size() * 9) continue;  // nearly every name
    if (side_word(word) != Side::kNone || is_digits(word) || part_of(word) != BodyPart::kNone)
      return "";
    return word;
  }
  return "";
}

}  // namespace dancelm
