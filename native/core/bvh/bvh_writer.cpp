// BVH writer for Clips: the SMPL skeleton with SMPL's joint names, in metres, so any BVH
// viewer shows generated motion and our reader maps it back onto SMPL one to one.
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "base/error.h"
#include "base/output_path.h"
#include "bvh/bvh_writer.h"

namespace dancelm {
namespace {

constexpr double kDegreesPerRadian = 57.295779513082320876798;
// ZYX, written as "Zrotation Yrotation Xrotation": R = Rz * Ry * Rx.
constexpr const char* kRotationOrder = "ZYX";

// 12 significant digits: degrees and metres come back to ~1e-10, far inside the 1e-5 that
// the round trip promises, without doubling the file size as 17 digits would.
void put_number(std::string* out, double value) {
  char buffer[32];
  // Avoid "-0", which some viewers parse badly.
  if (value == 0.0) value = 0.0;
  std::snprintf(buffer, sizeof buffer, "%.12g", value);
  *out += buffer;
}

// End Sites give viewers a bone to draw for the leaves: half the leaf's own offset onward
// (hands, feet), or straight up for the head.
Vec3 end_site_offset(const Skeleton& smpl, int joint) {
  if (smpl.names[joint] == "head") return Vec3(0.0, 0.1, 0.0);
  return 0.5 * smpl.offsets[joint];
}

void put_joint(std::string* out, const Skeleton& smpl, int joint, int depth) {
  const std::string indent(depth, '\t');
  *out += indent + (joint == 0 ? "ROOT " : "JOINT ") + smpl.names[joint] + "\n" + indent + "{\n";
  *out += indent + "\tOFFSET";
  for (int a = 0; a < 3; ++a) {
    *out += " ";
    put_number(out, joint == 0 ? 0.0 : smpl.offsets[joint][a]);
  }
  *out += "\n" + indent +
          (joint == 0 ? "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"
                      : "\tCHANNELS 3 Zrotation Yrotation Xrotation\n");
  const std::vector<int> children = smpl.children(joint);
  for (int child : children) put_joint(out, smpl, child, depth + 1);
  if (children.empty()) {
    const Vec3 end = end_site_offset(smpl, joint);
    *out += indent + "\tEnd Site\n" + indent + "\t{\n" + indent + "\t\tOFFSET";
    for (int a = 0; a < 3; ++a) {
      *out += " ";
      put_number(out, end[a]);
    }
    *out += "\n" + indent + "\t}\n";
  }
  *out += indent + "}\n";
}

// Joints in the order the hierarchy lists them (depth first), which is the order of the
// values on each frame line.
void depth_first(const Skeleton& smpl, int joint, std::vector<int>* order) {
  order->push_back(joint);
  for (int child : smpl.children(joint)) depth_first(smpl, child, order);
}

}  // namespace

std::string format_bvh(const Clip& clip) {
  validate_clip(clip, "write_bvh");
  const Skeleton& smpl = smpl_skeleton();
  std::string out = "HIERARCHY\n";
  put_joint(&out, smpl, 0, 0);
  std::vector<int> order;
  depth_first(smpl, 0, &order);
  out += "MOTION\nFrames: " + std::to_string(clip.frames()) + "\nFrame Time: ";
  put_number(&out, 1.0 / clip.fps);
  out += "\n";
  for (int t = 0; t < clip.frames(); ++t) {
    for (int a = 0; a < 3; ++a) {
      put_number(&out, clip.trans[t][a]);
      out += " ";
    }
    for (size_t n = 0; n < order.size(); ++n) {
      const Vec3 euler =
          matrix_to_euler(axis_angle_to_matrix(clip.rotation(t, order[n])), kRotationOrder);
      for (int a = 0; a < 3; ++a) {
        put_number(&out, euler[a] * kDegreesPerRadian);
        out += (n + 1 == order.size() && a == 2) ? "\n" : " ";
      }
    }
  }
  return out;
}

void write_bvh(const Clip& clip, const std::string& path) {
  const std::string text = format_bvh(clip);
  // Temporary name (output_path.h) then rename, so a reader never sees half a file and a
  // failed write leaves any earlier file in place.
  // Failures name the file and the system's reason (a full disk: "No space left on device").
  const std::string temporary = temporary_name(path);
  {
    errno = 0;
    std::ofstream file(temporary, std::ios::binary | std::ios::trunc);
    if (!file)
      throw Error(path + ": cannot open '" + temporary + "' for writing: " + std::strerror(errno));
    file.write(text.data(), static_cast<std::streamsize>(text.size()));
    int error = file ? 0 : errno;
    file.close();
    if (!file && error == 0) error = errno;
    if (!file) {
      std::remove(temporary.c_str());
      throw Error(path + ": cannot write '" + temporary + "': " + std::strerror(error));
    }
  }
  if (std::rename(temporary.c_str(), path.c_str()) != 0) {
    const int error = errno;
    std::remove(temporary.c_str());
    throw Error(path + ": cannot rename '" + temporary +
                "' to the destination: " + std::strerror(error));
  }
}

}  // namespace dancelm
