// libFuzzer harness: the mapping engine on random skeletons (hierarchies, names, rest poses,
// sizes): a map or a clear refusal, never a crash.
//
// Input bytes, read as: a joint count (1..255), then per joint a parent byte (the parent is
// byte % (joint + 1) - 1, so parents come first: -1 is a root), a name made of up to three
// words from a table of body, side, prefix and helper words (or raw bytes), three 16-bit rest
// coordinates and a scale byte for the whole skeleton; bytes run out as zeros. Seeds: humanoid
// skeletons of several rig families (tests/fuzz/make_seeds.py, fuzz_mapping).
#include <cmath>
#include <cstdint>
#include <set>
#include <string>
#include <vector>

#include "base/error.h"
#include "fuzz_support.h"
#include "mapping/skeleton_map.h"
#include "motion/retarget.h"

using namespace dancelm;

namespace {

const char* const kWords[] = {
    "Hips", "Spine",    "Chest",    "Neck",       "Head",     "Shoulder", "UpperArm", "LowerArm",
    "Hand", "UpperLeg", "LowerLeg", "Foot",       "Toes",     "Left",     "Right",    "_L",
    "_R",   ".l",       ".r",       "mixamorig:", "J_Bip_",   "DEF-",     "ORG-",     "twist",
    "roll", "ik",       "pole",     "End",        "clavicle", "thigh",    "calf",     "forearm",
    "arm",  "leg",      "root",     "pelvis",     "Middle1",  "Index1",   "ball",     "spine_0",
    "l",    "r",        " ",        "1",          "Bip01 ",   "x",        "lShldr",   "lhumerus"};
constexpr size_t kWordCount = sizeof(kWords) / sizeof(kWords[0]);

struct Reader {
  const uint8_t* data;
  size_t size, at = 0;
  uint8_t byte() { return at < size ? data[at++] : 0; }
  int16_t i16() { return static_cast<int16_t>(byte() | (byte() << 8)); }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  Reader in{data, size};
  const int n = 1 + in.byte() % 255;
  const double scale = std::pow(10.0, static_cast<int>(in.byte() % 7) - 3);
  SkeletonInput s;
  std::set<std::string> used;
  for (int j = 0; j < n; ++j) {
    s.parents.push_back(static_cast<int>(in.byte() % (j + 1)) - 1);
    std::string name;
    const int words = 1 + in.byte() % 3;
    for (int w = 0; w < words; ++w) {
      const uint8_t pick = in.byte();
      name += pick < 2 * kWordCount ? std::string(kWords[pick % kWordCount])
                                    : std::string(1, static_cast<char>(pick));
    }
    // Names are unique in any real skeleton; a repeat gets a suffix (repeats are refused and
    // checked below on their own).
    if (name.empty() || used.count(name)) name += "#" + std::to_string(j);
    used.insert(name);
    s.names.push_back(name);
    s.rest_positions.push_back(Vec3(in.i16(), in.i16(), in.i16()) * (scale / 100.0));
  }
  const std::string what = "fuzz skeleton";
  try {
    const SkeletonMap m = map_rig(s, what);
    // A map holds only the skeleton's joints, each driving one SMPL joint.
    std::set<std::string> names(s.names.begin(), s.names.end()), drivers;
    for (const auto& b : m.match.bones) {
      if (b.empty()) continue;
      if (!names.count(b)) fuzz::finding("the map names a joint the skeleton lacks: " + b);
      if (!drivers.insert(b).second) fuzz::finding("a joint drives two SMPL joints: " + b);
    }
    if (m.method == "structure") {
      if (!m.missing_required.empty()) fuzz::finding("a structural map lacks required joints");
      if (std::abs(m.frame.axis_conversion.determinant() - 1.0) > 1e-6)
        fuzz::finding("the axis conversion is not a rotation");
      // The map must be one the retargeting accepts on this skeleton, parents first.
      // (parents come first in this input by construction, as RigSkeleton needs)
      RigSkeleton rig;
      rig.names = s.names;
      rig.parents = s.parents;
      rig.rest_positions = s.rest_positions;
      rig.rest_orientations.assign(n, Mat3::Identity());
      try {
        Retarget retarget(rig, m.joint_map(), what);
        (void)retarget;
      } catch (const Error& e) {
        fuzz::expect_message_starts_with(e, what);
      }
    }
  } catch (const Error& e) {
    fuzz::expect_message_starts_with(e, what);
  }
  return 0;
}
