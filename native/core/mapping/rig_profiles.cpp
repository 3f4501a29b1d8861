// The rig-family profiles and their matching by names (see rig_profiles.h).
//
// Why the profiles hold what they hold:
// - chains: further bones sharing an SMPL joint's rotation (Daz's bend/twist bones, a neck of
//   two bones), with how they share it (retarget.h: "twist" spreads the twist, "bend" the
//   whole rotation);
// - positions: the bone whose head marks an SMPL joint's place when the keyed control sits
//   elsewhere (a generated Rigify rig's torso pivots in the belly: its ORG- bones mark the
//   joints);
// - settings: custom properties the rig must have for the keys to drive it (a generated
//   Rigify rig's limbs switched to FK, its neck and head following the chest);
// - follows: bones a constraint makes copy another bone's transform, so that they move as its
//   children (a generated Rigify rig's arm hangs from ORG-shoulder.L, which copies the
//   shoulder.L control);
// - root_motion: the bone that takes the root translation keys when the top of the rig's
//   hierarchy is not one an animator touches (a generated Rigify rig's top bone is the hidden
//   MCH-torso.parent; its body control is torso, the master control being root);
// - priority: among profiles mapping nearly as many joints, the higher one wins (a generated
//   Rigify rig also holds a complete DEF- skeleton, but keys there are overridden by its
//   constraints, so the FK controls must win).
// The CMU and Daz BVH profiles take their names from the BVH conventions
// (skeleton_conventions.h), so a rig named like a converted CMU file maps as the file does.
#include "mapping/rig_profiles.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <map>
#include <set>

#include "base/error.h"
#include "mapping/skeleton_conventions.h"
#include "motion/skeleton.h"

namespace dancelm {
namespace {

using Table = std::vector<std::pair<std::string, std::vector<std::string>>>;

std::string replace_all(std::string text, const std::string& from, const std::string& to) {
  for (size_t at = text.find(from); at != std::string::npos; at = text.find(from, at + to.size()))
    text.replace(at, from.size(), to);
  return text;
}

// "side_x" entries whose names hold {s}/{S}/{side} become left_x and right_x with l/L/Left
// and r/R/Right; other entries are kept as they are.
Table sided(const Table& table) {
  Table out;
  for (const auto& [joint, names] : table) {
    if (joint.rfind("side_", 0) != 0) {
      out.emplace_back(joint, names);
      continue;
    }
    const std::string base = joint.substr(5);
    for (const auto& [side, s, S] : {std::array<const char*, 3>{"Left", "l", "L"},
                                     std::array<const char*, 3>{"Right", "r", "R"}}) {
      std::vector<std::string> expanded;
      for (const auto& n : names)
        expanded.push_back(
            replace_all(replace_all(replace_all(n, "{side}", side), "{s}", s), "{S}", S));
      std::string lower = side;
      lower[0] = static_cast<char>(std::tolower(static_cast<unsigned char>(lower[0])));
      out.emplace_back(lower + "_" + base, expanded);
    }
  }
  return out;
}

std::vector<std::vector<std::string>> per_joint(const Table& table) {
  std::vector<std::vector<std::string>> out(kSmplJointCount);
  for (const auto& [joint, names] : table) out[smpl_joint_index(joint)] = names;
  return out;
}

RigProfile base_profile(const std::string& name, const std::string& description,
                        const Table& joints) {
  RigProfile p;
  p.name = name;
  p.description = description;
  p.joints = per_joint(joints);
  p.chains.assign(kSmplJointCount, {});
  p.chain_modes.assign(kSmplJointCount, "");
  p.positions.assign(kSmplJointCount, "");
  return p;
}

// The candidates of a BVH convention, one per mapped joint.
Table convention_table(const std::string& name) {
  Table out;
  const auto& map = bvh_convention(name).smpl_to_bvh;
  for (int j = 0; j < kSmplJointCount; ++j)
    if (!map[j].empty()) out.emplace_back(smpl_skeleton().names[j], std::vector{map[j]});
  return out;
}

const Table kRigifySpine = {{"pelvis", {"spine"}},     {"spine1", {"spine.001"}},
                            {"spine2", {"spine.002"}}, {"spine3", {"spine.003"}},
                            {"neck", {"spine.004"}},   {"head", {"spine.006"}}};
const Table kRigifyLimbs = {{"side_hip", {"thigh.{S}"}},       {"side_knee", {"shin.{S}"}},
                            {"side_ankle", {"foot.{S}"}},      {"side_foot", {"toe.{S}"}},
                            {"side_collar", {"shoulder.{S}"}}, {"side_shoulder", {"upper_arm.{S}"}},
                            {"side_elbow", {"forearm.{S}"}},   {"side_wrist", {"hand.{S}"}},
                            {"side_hand", {"f_middle.01.{S}"}}};

Table rigify_table() {
  Table all = kRigifySpine;
  for (const auto& e : sided(kRigifyLimbs)) all.push_back(e);
  return all;
}

RigProfile smpl_profile() {
  const Table meshcapade = sided({{"pelvis", {"Pelvis"}},
                                  {"spine1", {"Spine1"}},
                                  {"spine2", {"Spine2"}},
                                  {"spine3", {"Spine3"}},
                                  {"neck", {"Neck"}},
                                  {"head", {"Head"}},
                                  {"side_hip", {"{S}_Hip"}},
                                  {"side_knee", {"{S}_Knee"}},
                                  {"side_ankle", {"{S}_Ankle"}},
                                  {"side_foot", {"{S}_Foot"}},
                                  {"side_collar", {"{S}_Collar"}},
                                  {"side_shoulder", {"{S}_Shoulder"}},
                                  {"side_elbow", {"{S}_Elbow"}},
                                  {"side_wrist", {"{S}_Wrist"}},
                                  {"side_hand", {"{S}_Hand"}}});
  Table joints;
  for (const auto& [joint, names] : meshcapade) {
    std::vector<std::string> candidates{joint};
    candidates.insert(candidates.end(), names.begin(), names.end());
    joints.emplace_back(joint, candidates);
  }
  RigProfile p = base_profile("SMPL",
                              "SMPL joint names (smplx: pelvis, left_hip, ...) and the Meshcapade "
                              "SMPL add-on's (Pelvis, L_Hip, ...)",
                              joints);
  p.prefixes = {"m_avg_", "f_avg_", "smpl_", "smplx_"};
  return p;
}

RigProfile mixamo_profile() {
  RigProfile p = base_profile(
      "Mixamo",
      "Mixamo characters (mixamorig:Hips, mixamorig:LeftUpLeg, ...; with or without the prefix)",
      sided({{"pelvis", {"Hips"}},
             {"spine1", {"Spine"}},
             {"spine2", {"Spine1"}},
             {"spine3", {"Spine2"}},
             {"neck", {"Neck"}},
             {"head", {"Head"}},
             {"side_hip", {"{side}UpLeg"}},
             {"side_knee", {"{side}Leg"}},
             {"side_ankle", {"{side}Foot"}},
             {"side_foot", {"{side}ToeBase"}},
             {"side_collar", {"{side}Shoulder"}},
             {"side_shoulder", {"{side}Arm"}},
             {"side_elbow", {"{side}ForeArm"}},
             {"side_wrist", {"{side}Hand"}},
             {"side_hand", {"{side}HandMiddle1"}}}));
  p.prefixes = {"mixamorig"};
  return p;
}

RigProfile rigify_metarig_profile() {
  RigProfile p = base_profile(
      "Rigify metarig", "Rigify's human metarig (spine, spine.001, ..., thigh.L, upper_arm.L, ...)",
      rigify_table());
  p.chains[smpl_joint_index("neck")] = {"spine.005"};
  return p;
}

RigProfile rigify_def_profile() {
  Table def;
  for (const auto& [joint, names] : rigify_table()) {
    std::vector<std::string> prefixed;
    for (const auto& n : names) prefixed.push_back("DEF-" + n);
    def.emplace_back(joint, prefixed);
  }
  RigProfile p = base_profile(
      "Rigify DEF",
      "Rigify's deform bones (DEF-spine, DEF-thigh.L, DEF-upper_arm.L, ...), e.g. a game-engine "
      "export",
      def);
  p.chains[smpl_joint_index("neck")] = {"DEF-spine.005"};
  for (const auto& [side, S] : {std::pair{"left", "L"}, std::pair{"right", "R"}})
    for (const auto& [j, b] : {std::pair{"hip", "thigh"}, std::pair{"knee", "shin"},
                               std::pair{"shoulder", "upper_arm"}, std::pair{"elbow", "forearm"}})
      p.chains[smpl_joint_index(std::string(side) + "_" + j)] = {std::string("DEF-") + b + "." + S +
                                                                 ".001"};
  return p;
}

// A generated Rigify rig: keys go on the FK controls. The torso control pivots between
// spine.001 and spine.002 and carries the upper spine; the lower spine hangs from it in
// reverse (spine_fk.001, spine_fk), so SMPL's spine1 drives the torso and the pelvis drives
// spine_fk. The ORG- bones (the metarig's bones, which follow the controls) mark where each
// joint is. Rigify's conventions: `root` is the master control that places the whole
// character (IK targets included), `torso` the body control that carries hips, spine and, with
// the limbs in FK, the legs and arms: a dancer's travel and bounce go on the torso.
RigProfile rigify_fk_profile() {
  const Table controls = sided({{"pelvis", {"spine_fk"}},
                                {"spine1", {"torso"}},
                                {"spine2", {"spine_fk.002"}},
                                {"spine3", {"spine_fk.003"}},
                                {"neck", {"neck"}},
                                {"head", {"head"}},
                                {"side_hip", {"thigh_fk.{S}"}},
                                {"side_knee", {"shin_fk.{S}"}},
                                {"side_ankle", {"foot_fk.{S}"}},
                                {"side_foot", {"toe_fk.{S}"}},
                                {"side_collar", {"shoulder.{S}"}},
                                {"side_shoulder", {"upper_arm_fk.{S}"}},
                                {"side_elbow", {"forearm_fk.{S}"}},
                                {"side_wrist", {"hand_fk.{S}"}}});
  RigProfile p = base_profile("Rigify FK",
                              "A generated Rigify rig: FK controls (torso, spine_fk.*, thigh_fk.L, "
                              "upper_arm_fk.L, ...) with the limbs switched to FK; the DEF- bones "
                              "follow",
                              controls);
  std::set<std::string> controlled;
  for (const auto& entry : controls) controlled.insert(entry.first);
  for (const auto& [joint, names] : rigify_table())
    if (controlled.count(joint)) p.positions[smpl_joint_index(joint)] = "ORG-" + names[0];
  p.settings.push_back({"torso", {{"neck_follow", 1.0}, {"head_follow", 1.0}}});
  for (const char* limb : {"thigh", "upper_arm"})
    for (const char* S : {"L", "R"})
      p.settings.push_back(
          {std::string(limb) + "_parent." + S, {{"IK_FK", 1.0}, {"FK_limb_follow", 0.0}}});
  for (const char* S : {"L", "R"})
    p.follows.emplace_back(std::string("ORG-shoulder.") + S, std::string("shoulder.") + S);
  p.root_motion = "torso";
  p.priority = 1;
  p.note = "fingers are not keyed (the finger controls hang from constrained DEF- bones)";
  return p;
}

RigProfile daz_profile() {
  Table genesis = sided({{"pelvis", {"hip"}},
                         {"spine1", {"abdomenLower"}},
                         {"spine2", {"abdomenUpper", "abdomen2"}},
                         {"spine3", {"chestLower"}},
                         {"neck", {"neckLower"}},
                         {"head", {"head"}},
                         {"side_hip", {"{s}ThighBend"}},
                         {"side_knee", {"{s}Shin"}},
                         {"side_ankle", {"{s}Foot"}},
                         {"side_foot", {"{s}Toe"}},
                         {"side_collar", {"{s}Collar"}},
                         {"side_shoulder", {"{s}ShldrBend"}},
                         {"side_elbow", {"{s}ForearmBend"}},
                         {"side_wrist", {"{s}Hand"}},
                         {"side_hand", {"{s}Mid1"}}});
  // The Daz/SecondLife BVH names as further candidates (each once).
  for (const auto& entry : convention_table("daz43")) {
    const std::string& joint = entry.first;
    const std::vector<std::string>& names = entry.second;
    auto at = std::find_if(genesis.begin(), genesis.end(),
                           [&](const auto& e) { return e.first == joint; });
    if (at == genesis.end()) {
      genesis.emplace_back(joint, names);
      continue;
    }
    for (const auto& n : names)
      if (std::find(at->second.begin(), at->second.end(), n) == at->second.end())
        at->second.push_back(n);
  }
  RigProfile p = base_profile("Daz Genesis",
                              "Daz Genesis 3/8 (hip, abdomenLower, chestUpper, neckLower, "
                              "lShldrBend, lThighBend, ...) and the Daz/SecondLife BVH (hip, "
                              "abdomen, chest, lShldr, lThigh, ...)",
                              genesis);
  p.chains[smpl_joint_index("spine3")] = {"chestUpper"};
  p.chains[smpl_joint_index("neck")] = {"neckUpper"};
  for (const auto& [side, s] : {std::pair{"left", "l"}, std::pair{"right", "r"}})
    for (const auto& [j, b] :
         {std::pair{"hip", "Thigh"}, std::pair{"shoulder", "Shldr"}, std::pair{"elbow", "Forearm"}})
      p.chains[smpl_joint_index(std::string(side) + "_" + j)] = {std::string(s) + b + "Twist"};
  return p;
}

std::vector<RigProfile> make_profiles() {
  std::vector<RigProfile> all;
  all.push_back(smpl_profile());
  all.push_back(mixamo_profile());
  all.push_back(rigify_metarig_profile());
  all.push_back(rigify_def_profile());
  all.push_back(rigify_fk_profile());
  all.push_back(base_profile("CMU MotionBuilder",
                             "CMU cgspeed MotionBuilder-friendly BVH names (Hips, LowerBack, "
                             "Spine, Neck, Neck1, LeftArm, ...)",
                             convention_table("cgspeed_mb31")));
  all.push_back(base_profile("CMU 3dsMax",
                             "CMU cgspeed 3dsMax-friendly BVH names (Hips, LeftHip, lowerback, "
                             "Chest, lowerneck, LeftCollar, ...)",
                             convention_table("cgspeed_max31")));
  all.push_back(daz_profile());
  return all;
}

std::string join(const std::vector<std::string>& names, const std::string& separator = ", ") {
  std::string out;
  for (size_t k = 0; k < names.size(); ++k) out += (k ? separator : "") + names[k];
  return out;
}

}  // namespace

ProfileMatch::ProfileMatch()
    : bones(kSmplJointCount),
      chains(kSmplJointCount),
      chain_modes(kSmplJointCount),
      positions(kSmplJointCount) {}

int ProfileMatch::count() const {
  return static_cast<int>(
      std::count_if(bones.begin(), bones.end(), [](const std::string& b) { return !b.empty(); }));
}

std::vector<std::string> ProfileMatch::missing() const {
  std::vector<std::string> out;
  for (int j = 0; j < kSmplJointCount; ++j)
    if (bones[j].empty()) out.push_back(smpl_skeleton().names[j]);
  return out;
}

const std::vector<RigProfile>& rig_profiles() {
  static const std::vector<RigProfile> all = make_profiles();
  return all;
}

const RigProfile& rig_profile(const std::string& name) {
  std::vector<std::string> names;
  for (const auto& p : rig_profiles()) {
    if (p.name == name) return p;
    names.push_back(p.name);
  }
  std::sort(names.begin(), names.end());
  throw Error("unknown rig preset '" + name + "' (known: " + join(names) + ")");
}

std::string normalise_bone_name(const std::string& name, const std::vector<std::string>& prefixes) {
  const size_t colon = name.rfind(':');
  std::string n = colon == std::string::npos ? name : name.substr(colon + 1);
  for (auto& c : n) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  for (const auto& p : prefixes) {
    std::string lower = p;
    for (auto& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (n.rfind(lower, 0) == 0) {
      n = n.substr(lower.size());
      break;
    }
  }
  std::string out;
  for (char c : n)
    if (!std::isspace(static_cast<unsigned char>(c)) && c != '_' && c != '.' && c != '-')
      out.push_back(c);
  return out;
}

std::string missing_joints_note(const std::vector<std::string>& missing) {
  if (missing.empty()) return "";
  return "not on this rig: " + join(missing) +
         " (left at rest when reading keys, not written when writing)";
}

ProfileMatch resolve_profile(const std::vector<std::string>& bone_names, const RigProfile& profile,
                             bool missing_note) {
  std::map<std::string, std::string> by_key;
  for (const auto& b : bone_names) by_key.emplace(normalise_bone_name(b, profile.prefixes), b);
  auto lookup = [&](const std::string& name) -> const std::string* {
    const auto at = by_key.find(normalise_bone_name(name, profile.prefixes));
    return at == by_key.end() ? nullptr : &at->second;
  };
  ProfileMatch m;
  m.profile = profile.name;
  std::set<std::string> used;
  for (int j = 0; j < kSmplJointCount; ++j)
    for (const auto& candidate : profile.joints[j]) {
      const std::string* b = lookup(candidate);
      if (b && !used.count(*b)) {
        m.bones[j] = *b;
        used.insert(*b);
        break;
      }
    }
  for (int j = 0; j < kSmplJointCount; ++j) {
    if (m.bones[j].empty() || profile.chains[j].empty()) continue;
    std::vector<std::string> found;
    for (const auto& n : profile.chains[j]) {
      const std::string* b = lookup(n);
      if (b && !used.count(*b)) found.push_back(*b);
    }
    if (found.empty()) continue;
    used.insert(found.begin(), found.end());
    m.chains[j] = found;
    m.chain_modes[j] = profile.chain_modes[j];
  }
  for (int j = 0; j < kSmplJointCount; ++j) {
    if (m.bones[j].empty() || profile.positions[j].empty()) continue;
    if (const std::string* b = lookup(profile.positions[j])) m.positions[j] = *b;
  }
  const std::set<std::string> present(bone_names.begin(), bone_names.end());
  for (const auto& entry : profile.settings)
    if (present.count(entry.first)) m.settings.push_back(entry);
  for (const auto& [bone, followed] : profile.follows)
    if (present.count(bone) && present.count(followed)) m.follows.emplace_back(bone, followed);
  if (present.count(profile.root_motion)) m.root_motion = profile.root_motion;
  if (!profile.note.empty()) m.notes.push_back(profile.name + ": " + profile.note);
  if (missing_note && m.count() < kSmplJointCount)
    m.notes.push_back(missing_joints_note(m.missing()));
  return m;
}

ProfileMatch detect_profile(const std::vector<std::string>& bone_names) {
  std::vector<ProfileMatch> results;
  std::vector<int> priorities;
  for (const auto& p : rig_profiles()) {
    ProfileMatch m = resolve_profile(bone_names, p, false);
    if (m.count() == 0) continue;
    results.push_back(std::move(m));
    priorities.push_back(p.priority);
  }
  if (results.empty()) {
    ProfileMatch none;
    none.notes.push_back("no preset matches these bone names; map the joints by hand");
    return none;
  }
  int top = 0;
  for (const auto& m : results) top = std::max(top, m.count());
  size_t best = results.size();
  for (size_t k = 0; k < results.size(); ++k) {
    if (results[k].count() < top - kProfilePriorityMargin) continue;
    if (best == results.size() || priorities[k] > priorities[best] ||
        (priorities[k] == priorities[best] && results[k].count() > results[best].count()))
      best = k;
  }
  ProfileMatch chosen = results[best];
  std::vector<size_t> order(results.size());
  for (size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return results[a].count() > results[b].count(); });
  for (size_t k : order)
    if (k != best && results[k].count() >= std::max(1, chosen.count() / 2))
      chosen.alternatives.emplace_back(results[k].profile, results[k].count());
  if (chosen.count() < top) {
    std::vector<std::string> more;
    for (const auto& [p, n] : chosen.alternatives)
      if (n > chosen.count()) more.push_back(p + " " + std::to_string(n));
    chosen.notes.push_back("picked " + chosen.profile + " (" + std::to_string(chosen.count()) +
                           " joints) over presets mapping more: " + join(more));
  }
  if (!chosen.alternatives.empty()) {
    std::vector<std::string> also;
    for (const auto& [p, n] : chosen.alternatives)
      also.push_back(p + " (" + std::to_string(n) + " joints)");
    chosen.notes.push_back("other presets also match: " + join(also) +
                           "; pick one by name if the guess is wrong");
  }
  if (chosen.count() < kSmplJointCount)
    chosen.notes.push_back(missing_joints_note(chosen.missing()));
  return chosen;
}

}  // namespace dancelm
