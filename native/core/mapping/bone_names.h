// What a bone's name says: its words (namespaces, rig prefixes and a character's name dropped,
// camelCase, separators and digits split), its side and the body part its words name. Names
// only propose: skeleton_structure.h decides each joint by its place in the hierarchy and
// uses these proposals to find the hands, feet and head, to set twist and helper bones aside,
// and as evidence for a joint's confidence.
#pragma once
#include <string>
#include <vector>

namespace dancelm {

enum class Side { kNone, kLeft, kRight };

// Body parts a name may name. Several SMPL joints share a word in some rig families
// ("shoulder" is the collar in Mixamo, the upper arm in Daz and SMPL): a part is only what
// the word suggests.
enum class BodyPart {
  kNone,
  kRoot,  // root, world, master, reference: a helper above the hips
  kHips,
  kSpine,
  kNeck,
  kHead,
  kCollar,
  kShoulder,  // "shoulder": collar or upper arm, by the chain
  kUpperArm,
  kForearm,
  kHand,
  kFinger,
  kThigh,
  kShin,
  kFoot,
  kToe,
};

const char* body_part_name(BodyPart part);

struct BoneName {
  std::vector<std::string> words;  // lower case, the side word removed
  Side side = Side::kNone;
  BodyPart part = BodyPart::kNone;
  bool twist = false;   // twist, roll, bend-helper of the bone above: shares its rotation
  bool helper = false;  // IK, pole, control, end, nub, tip, target, a face or prop bone
};

// Lower case words of a name: "mixamorig:LeftUpLeg" -> mixamorig, left, up, leg;
// "J_Bip_L_UpperArm" -> j, bip, l, upper, arm; "lShldrBend" -> l, shldr, bend.
std::vector<std::string> name_words(const std::string& name);

// The analysis of one name. `common_first_word`: a word that begins (nearly) every name of the
// skeleton, a character's or exporter's name, dropped like a prefix ("" : none).
BoneName analyse_bone_name(const std::string& name, const std::string& common_first_word = "");

// The first word most names of a skeleton share when it is not a body word (a character's
// name, "bip01", "cc"), or "".
std::string common_first_word(const std::vector<std::string>& names);

}  // namespace dancelm
