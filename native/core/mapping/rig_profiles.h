// Rig-family profiles: what the mapping engine knows of the rig families it has met, beyond
// what names and hierarchy tell (rig_profiles.cpp says why each is as it is). A profile lists,
// per SMPL joint, the bone names the family uses for it, and what some families need besides:
// chains of bones sharing a joint's rotation, bones marking a joint's place, custom properties
// the rig must have, bones a constraint makes follow another, the root motion bone and a
// priority. Profiles are matched by normalised names (normalise_bone_name); a rig no profile
// maps fully is mapped by its structure (skeleton_structure.h).
#pragma once
#include <string>
#include <utility>
#include <vector>

namespace dancelm {

using RigSetting = std::pair<std::string, double>;  // custom property, value

struct RigProfile {
  std::string name;  // shown to the animator, the `rig_preset` value
  std::string description;
  std::vector<std::vector<std::string>> joints;  // per SMPL joint: candidate bone names
  std::vector<std::string> prefixes;             // stripped before comparing (after any "ns:")
  std::vector<std::vector<std::string>> chains;  // per SMPL joint: bones after the driving one
  std::vector<std::string> chain_modes;          // per SMPL joint: "", "twist" or "bend"
  std::vector<std::string> positions;            // per SMPL joint: bone marking its place
  std::vector<std::pair<std::string, std::vector<RigSetting>>> settings;  // bone -> properties
  std::vector<std::pair<std::string, std::string>> follows;               // bone -> bone it copies
  std::string root_motion;  // bone keyed with the root translation ("": the top bone)
  int priority = 0;         // among profiles mapping nearly as many joints, the higher wins
  std::string note;
};

// Profiles within this many joints of the best one compete by priority.
constexpr int kProfilePriorityMargin = 3;

// A profile resolved on one rig: the bones it found (a bone drives one joint at most).
struct ProfileMatch {
  std::string profile;                           // "" : no profile matched
  std::vector<std::string> bones;                // per SMPL joint ("" : unmapped)
  std::vector<std::vector<std::string>> chains;  // per SMPL joint
  std::vector<std::string> chain_modes;          // per SMPL joint ("" : the default, twist)
  std::vector<std::string> positions;            // per SMPL joint
  std::vector<std::pair<std::string, std::vector<RigSetting>>> settings;
  std::vector<std::pair<std::string, std::string>> follows;
  std::string root_motion;
  std::vector<std::pair<std::string, int>> alternatives;  // other profiles that matched
  std::vector<std::string> notes;

  ProfileMatch();
  int count() const;
  std::vector<std::string> missing() const;  // SMPL joints with no bone, SMPL order
};

const std::vector<RigProfile>& rig_profiles();
// Throws dancelm::Error listing the known names when `name` is unknown.
const RigProfile& rig_profile(const std::string& name);

// A bone name as profiles compare it: no namespace ("ns:"), no profile prefix, lower case, no
// separators (space, '_', '.', '-').
std::string normalise_bone_name(const std::string& name,
                                const std::vector<std::string>& prefixes = {});

// The profile's mapping on a rig with these bones. `missing_note`: add the note naming the
// SMPL joints the rig lacks.
ProfileMatch resolve_profile(const std::vector<std::string>& bone_names, const RigProfile& profile,
                             bool missing_note = true);
// The profile that fits best: the most joints, except that a higher priority wins among those
// within kProfilePriorityMargin joints of the best; notes say what was passed over, what else
// matched and what is missing. profile "" when none maps a joint.
ProfileMatch detect_profile(const std::vector<std::string>& bone_names);

// "not on this rig: ... (left at rest ...)" for these missing SMPL joints ("" when none).
std::string missing_joints_note(const std::vector<std::string>& missing);

}  // namespace dancelm
