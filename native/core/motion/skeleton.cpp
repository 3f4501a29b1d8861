#include "motion/skeleton.h"

#include "base/error.h"

namespace dancelm {

int Skeleton::find(const std::string& name) const {
  for (int j = 0; j < size(); ++j)
    if (names[j] == name) return j;
  return -1;
}

int Skeleton::index(const std::string& name, const std::string& what) const {
  const int j = find(name);
  if (j < 0) throw Error(what + ": no joint named '" + name + "'");
  return j;
}

std::vector<int> Skeleton::children(int joint) const {
  std::vector<int> out;
  for (int j = 0; j < size(); ++j)
    if (parents[j] == joint) out.push_back(j);
  return out;
}

void Skeleton::validate(const std::string& what) const {
  if (names.empty()) throw Error(what + ": skeleton has no joints");
  if (parents.size() != names.size() || offsets.size() != names.size())
    throw Error(what + ": skeleton names, parents and offsets differ in count");
  for (int j = 0; j < size(); ++j) {
    if (j == 0 ? parents[j] != -1 : (parents[j] < 0 || parents[j] >= j))
      throw Error(what + ": joint '" + names[j] + "' has parent " + std::to_string(parents[j]) +
                  " (the root must come first and every parent before its children)");
    if (!offsets[j].allFinite())
      throw Error(what + ": joint '" + names[j] + "' has a non-finite offset");
  }
}

std::vector<Vec3> Skeleton::rest_positions() const {
  std::vector<Vec3> out(size());
  for (int j = 0; j < size(); ++j)
    out[j] = (parents[j] < 0 ? Vec3::Zero() : out[parents[j]]) + offsets[j];
  return out;
}

WorldPose forward_kinematics(const Skeleton& skeleton, const Vec3& root_position,
                             const std::vector<Mat3>& local) {
  if (static_cast<int>(local.size()) != skeleton.size())
    throw Error("forward_kinematics: " + std::to_string(local.size()) + " rotations for " +
                std::to_string(skeleton.size()) + " joints");
  WorldPose pose;
  pose.rotations.resize(skeleton.size());
  pose.positions.resize(skeleton.size());
  for (int j = 0; j < skeleton.size(); ++j) {
    const int p = skeleton.parents[j];
    if (p < 0) {
      pose.rotations[j] = local[j];
      pose.positions[j] = root_position;
    } else {
      pose.rotations[j] = pose.rotations[p] * local[j];
      pose.positions[j] = pose.positions[p] + pose.rotations[p] * skeleton.offsets[j];
    }
  }
  return pose;
}

namespace {
struct SmplJoint {
  const char* name;
  int parent;
  double offset[3];
};

// Neutral-body SMPL joint offsets (metres, Y up, facing +Z), the widely used values also
// listed in ../shared/data/smpl_skeleton.json; embedded so inference needs no data folder.
const SmplJoint kSmplJoints[kSmplJointCount] = {
    {"pelvis", -1, {0.0, 0.0, 0.0}},
    {"left_hip", 0, {0.05858135, -0.08228004, -0.01766408}},
    {"right_hip", 0, {-0.06030973, -0.09051332, -0.01354254}},
    {"spine1", 0, {0.00443945, 0.12440352, -0.03838522}},
    {"left_knee", 1, {0.04345142, -0.38646945, 0.008037}},
    {"right_knee", 2, {-0.04325663, -0.38368791, -0.00484304}},
    {"spine2", 3, {0.00448844, 0.1379564, 0.02682033}},
    {"left_ankle", 4, {-0.01479032, -0.42687458, -0.037428}},
    {"right_ankle", 5, {0.01905555, -0.4200455, -0.03456167}},
    {"spine3", 6, {-0.00226458, 0.05603239, 0.00285505}},
    {"left_foot", 7, {0.04105436, -0.06028581, 0.12204243}},
    {"right_foot", 8, {-0.03483987, -0.06210566, 0.13032329}},
    {"neck", 9, {-0.0133902, 0.21163553, -0.03346758}},
    {"left_collar", 9, {0.07170245, 0.11399969, -0.01889817}},
    {"right_collar", 9, {-0.08295366, 0.11247234, -0.02370739}},
    {"head", 12, {0.01011321, 0.08893734, 0.05040987}},
    {"left_shoulder", 13, {0.12292141, 0.04520509, -0.019046}},
    {"right_shoulder", 14, {-0.11322832, 0.04685326, -0.00847207}},
    {"left_elbow", 16, {0.2553319, -0.01564902, -0.02294649}},
    {"right_elbow", 17, {-0.26012748, -0.01436928, -0.03126873}},
    {"left_wrist", 18, {0.26570925, 0.01269811, -0.00737473}},
    {"right_wrist", 19, {-0.26910836, 0.00679372, -0.00602676}},
    {"left_hand", 20, {0.08669055, -0.01063603, -0.01559429}},
    {"right_hand", 21, {-0.0887537, -0.00865157, -0.01010708}},
};
}  // namespace

const Skeleton& smpl_skeleton() {
  static const Skeleton skeleton = [] {
    Skeleton s;
    for (const auto& j : kSmplJoints) {
      s.names.emplace_back(j.name);
      s.parents.push_back(j.parent);
      s.offsets.emplace_back(j.offset[0], j.offset[1], j.offset[2]);
    }
    return s;
  }();
  return skeleton;
}

int smpl_joint_index(const std::string& name) {
  const int j = smpl_skeleton().find(name);
  if (j >= 0) return j;
  std::string valid;
  for (const auto& n : smpl_skeleton().names) valid += (valid.empty() ? "" : ", ") + n;
  throw Error("unknown SMPL joint '" + name + "' (valid: " + valid + ")");
}

}  // namespace dancelm
