// BVH conventions on the real CMU takes in ../shared/data/cmu and cmu_general (skipped,
// with the reason, where that folder is absent) and on self-made fixtures: detection,
// units, and the conversion's acceptance check: after mapping onto SMPL, each mapped bone
// points where the file's own forward kinematics points it (mean cosine >= 0.99 over all
// frames).
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <random>
#include <sstream>

#include "base/error.h"
#include "bvh/bvh_clip.h"
#include "bvh/bvh_conventions.h"
#include "bvh/bvh_writer.h"

namespace dancelm {
namespace {

std::string shared_data() {
  const char* env = std::getenv("DANCELM_SHARED_DATA");
  return env && *env ? env : DANCELM_SHARED_DATA;
}

bool exists(const std::string& path) { return std::ifstream(path).good(); }

#define REQUIRE_TAKE(path)                       \
  if (!exists(path))                             \
  GTEST_SKIP() << "shared data absent: " << path \
               << " (set DANCELM_SHARED_DATA to the folder holding cmu/)"

std::string take(const std::string& file) { return shared_data() + "/cmu/" + file; }
std::string general_take(const std::string& file) { return shared_data() + "/cmu_general/" + file; }

// A bone named by the SMPL joints at its ends; the file's bone runs between the joints
// that the convention maps to them.
struct Bone {
  const char* label;
  const char* from;
  const char* to;
};

// The six bones of the acceptance test, both sides where there are two. "pelvis->spine" is
// the file's first spine bone above the hips and "spine->neck" the bone from the top of
// its spine into the neck. In the cgspeed files the first spine bone is turned by the
// zero-length lower-back joint at the hips, which drives SMPL's spine1, so that bone is
// SMPL's spine1->spine2 there; in the Daz files it is hip->abdomen, SMPL's pelvis->spine1.
std::vector<Bone> acceptance_bones(const std::string& convention) {
  std::vector<Bone> bones = {
      {"left hip->knee", "left_hip", "left_knee"},
      {"right hip->knee", "right_hip", "right_knee"},
      {"left knee->ankle", "left_knee", "left_ankle"},
      {"right knee->ankle", "right_knee", "right_ankle"},
      {"left shoulder->elbow", "left_shoulder", "left_elbow"},
      {"right shoulder->elbow", "right_shoulder", "right_elbow"},
      {"left elbow->wrist", "left_elbow", "left_wrist"},
      {"right elbow->wrist", "right_elbow", "right_wrist"},
      {"spine->neck", "spine3", "neck"},
  };
  if (convention == "daz43")
    bones.push_back({"pelvis->spine", "pelvis", "spine1"});
  else
    bones.push_back({"pelvis->spine", "spine1", "spine2"});
  return bones;
}

struct BoneAgreement {
  double mean_cosine = 0.0;
  double min_cosine = 1.0;
};

BoneAgreement agreement(const Bvh& bvh, const Retarget& retarget, const Clip& clip,
                        const Bone& bone) {
  const int a = smpl_joint_index(bone.from), b = smpl_joint_index(bone.to);
  const int sa = retarget.rig_joint(a), sb = retarget.rig_joint(b);
  EXPECT_GE(sa, 0) << bone.label;
  EXPECT_GE(sb, 0) << bone.label;
  BoneAgreement result;
  if (sa < 0 || sb < 0) return result;
  const Mat3& axes = retarget.map().axis_conversion;
  for (int t = 0; t < bvh.frames; ++t) {
    const WorldPose source = bvh_world_pose(bvh, t);
    const std::vector<Vec3> smpl = clip_joint_positions(clip, t);
    const Vec3 u = axes * (source.positions[sb] - source.positions[sa]);
    const Vec3 v = smpl[b] - smpl[a];
    const double cosine = u.normalized().dot(v.normalized());
    result.mean_cosine += cosine / bvh.frames;
    result.min_cosine = std::min(result.min_cosine, cosine);
  }
  return result;
}

void check_take(const std::string& file, const std::string& convention,
                const std::string& unit_label, const std::string& path = "") {
  const Bvh bvh = read_bvh(path.empty() ? take(file) : path);
  const BvhConvention& detected = detect_bvh_convention(bvh.skeleton, bvh.source);
  EXPECT_EQ(detected.name, convention) << file;
  EXPECT_EQ(bvh_unit(detected, bvh).label, unit_label) << file;
  const Retarget retarget = bvh_retarget(bvh, detected);
  const Clip clip = bvh_to_clip(bvh);
  ASSERT_EQ(clip.frames(), bvh.frames);
  for (const Bone& bone : acceptance_bones(convention)) {
    const BoneAgreement a = agreement(bvh, retarget, clip, bone);
    std::printf("  %-22s %-28s mean cosine %.6f  min %.6f\n", file.c_str(), bone.label,
                a.mean_cosine, a.min_cosine);
    EXPECT_GE(a.mean_cosine, 0.99) << file << " " << bone.label;
  }
}

TEST(BvhConventions, CgspeedMotionBuilderBonesFollowTheFile) {
  REQUIRE_TAKE(take("05_20_cgspeed-mb.bvh"));
  check_take("05_20_cgspeed-mb.bvh", "cgspeed_mb31", "CMU units (1/0.45 inch)");
}

TEST(BvhConventions, Cgspeed3dsMaxBonesFollowTheFile) {
  REQUIRE_TAKE(take("94_01_cgspeed-max.bvh"));
  check_take("94_01_cgspeed-max.bvh", "cgspeed_max31", "CMU units (1/0.45 inch)");
  check_take("131_01.bvh", "cgspeed_max31", "CMU units (1/0.45 inch)");
}

TEST(BvhConventions, CmuAsfNamesBonesFollowTheFile) {
  REQUIRE_TAKE(general_take("16_01.bvh"));
  for (const char* file : {"16_01.bvh", "16_02.bvh"})
    check_take(file, "cmu_asf31", "CMU units (1/0.45 inch)", general_take(file));
}

TEST(BvhConventions, DazBonesFollowTheFile) {
  REQUIRE_TAKE(take("60_01_scaled.bvh"));
  check_take("60_01_scaled.bvh", "daz43", "centimetres / 128 (CMU salsa 'scaled' files)");
  check_take("05_20_cgspeed-daz.bvh", "daz43", "centimetres");
}

TEST(BvhConventions, OneTakeOnTwoSkeletonsLandsInTheSamePlace) {
  // 05_20 exists as a cgspeed MotionBuilder file (CMU units) and a Daz file (centimetres):
  // after conversion to metres the dancer must travel the same path on the floor.
  REQUIRE_TAKE(take("05_20_cgspeed-mb.bvh"));
  const Clip mb = read_bvh_clip(take("05_20_cgspeed-mb.bvh"));
  const Clip daz = read_bvh_clip(take("05_20_cgspeed-daz.bvh"));
  ASSERT_EQ(mb.frames(), daz.frames());
  double mean = 0.0, height_mb = 0.0;
  for (int t = 0; t < mb.frames(); ++t) {
    mean += std::hypot(mb.trans[t].x() - daz.trans[t].x(), mb.trans[t].z() - daz.trans[t].z()) /
            mb.frames();
    height_mb += mb.trans[t].y() / mb.frames();
  }
  std::printf(
      "  05_20 mb vs daz: mean horizontal pelvis distance %.3f m, mean pelvis height %.3f m\n",
      mean, height_mb);
  EXPECT_LT(mean, 0.1);
  EXPECT_GT(height_mb, 0.7);
  // And its limbs point the same way on SMPL whichever skeleton it came from (the two
  // conversions were solved separately, so they agree closely but not exactly: measured
  // 0.995-0.998 for legs and upper arms, 0.94 for forearms, whose Daz skeleton puts the
  // hand 17 degrees forward of the elbow at rest).
  for (const Bone& bone : acceptance_bones("daz43")) {
    if (std::string(bone.label) == "pelvis->spine" || std::string(bone.label) == "spine->neck")
      continue;
    const int a = smpl_joint_index(bone.from), b = smpl_joint_index(bone.to);
    double cosine = 0.0;
    for (int t = 0; t < mb.frames(); ++t) {
      const auto p = clip_joint_positions(mb, t), q = clip_joint_positions(daz, t);
      cosine += (p[b] - p[a]).normalized().dot((q[b] - q[a]).normalized()) / mb.frames();
    }
    std::printf("  05_20 mb vs daz on SMPL: %-22s mean cosine %.4f\n", bone.label, cosine);
    EXPECT_GT(cosine, 0.92) << bone.label;
  }
  EXPECT_LT(height_mb, 1.2);
}

TEST(BvhConventions, EveryManifestTakeIsDetectedAsItsListedSkeleton) {
  const std::string manifest = shared_data() + "/cmu_manifest.tsv";
  REQUIRE_TAKE(manifest);
  std::ifstream in(manifest);
  std::string line;
  std::getline(in, line);  // header: file dancer genre skeleton joints frames fps_as_written ...
  int files = 0;
  while (std::getline(in, line)) {
    std::istringstream fields(line);
    std::string file, dancer, genre, skeleton;
    int joints = 0, frames = 0;
    double fps = 0;
    fields >> file >> dancer >> genre >> skeleton >> joints >> frames >> fps;
    const Bvh bvh = read_bvh(take(file));
    EXPECT_EQ(detect_bvh_convention(bvh.skeleton, file).name, skeleton) << file;
    EXPECT_EQ(bvh.joints(), joints) << file;
    EXPECT_EQ(bvh.frames, frames) << file;
    EXPECT_NEAR(bvh.fps(), fps, 0.01) << file;
    ++files;
  }
  EXPECT_GE(files, 30);
}

// Leg length (hip to knee to ankle) at rest in metres, under the unit the reader picks.
double leg_metres(const Bvh& bvh, const BvhConvention& convention) {
  const auto rest = bvh.skeleton.rest_positions();
  auto at = [&](const char* smpl) {
    return rest[bvh.skeleton.index(convention.smpl_to_bvh[smpl_joint_index(smpl)])];
  };
  const double leg =
      (at("left_knee") - at("left_hip")).norm() + (at("left_ankle") - at("left_knee")).norm();
  return leg * bvh_unit(convention, bvh).metres_per_unit;
}

double smpl_leg_metres() {
  const auto rest = smpl_skeleton().rest_positions();
  auto at = [&](const char* name) { return rest[smpl_joint_index(name)]; };
  return (at("left_knee") - at("left_hip")).norm() + (at("left_ankle") - at("left_knee")).norm();
}

TEST(BvhConventions, EveryGeneralManifestTakeReadsAsItsListedSkeletonInMetres) {
  // cmu_general_manifest.tsv: file dancer genre category skeleton joints frames fps_as_written
  // description ... (tab-separated; the description has spaces).
  const std::string manifest = shared_data() + "/cmu_general_manifest.tsv";
  REQUIRE_TAKE(manifest);
  std::ifstream in(manifest);
  std::string line;
  std::getline(in, line);
  std::map<std::string, int> per_skeleton;
  double shortest = 1e9, longest = 0.0, lowest_hips = 1e9, highest_hips = 0.0;
  while (std::getline(in, line)) {
    std::vector<std::string> fields;
    std::istringstream row(line);
    for (std::string field; std::getline(row, field, '\t');) fields.push_back(field);
    ASSERT_GE(fields.size(), 8u) << line;
    const std::string& file = fields[0];
    const std::string& skeleton = fields[4];
    const Bvh bvh = read_bvh(general_take(file));
    const BvhConvention& detected = detect_bvh_convention(bvh.skeleton, file);
    EXPECT_EQ(detected.name, skeleton) << file;
    EXPECT_EQ(bvh.joints(), std::stoi(fields[5])) << file;
    EXPECT_EQ(bvh.frames, std::stoi(fields[6])) << file;
    EXPECT_NEAR(bvh.fps(), std::stod(fields[7]), 0.01) << file;
    // Units: the leg comes out within 15% of SMPL's, and the pelvis stands at a human
    // height over the take (jumps and climbs move it, but not by metres on average).
    const double leg = leg_metres(bvh, detected);
    EXPECT_NEAR(leg / smpl_leg_metres(), 1.0, 0.15) << file << ": leg " << leg << " m";
    const Clip clip = bvh_to_clip(bvh);
    ASSERT_EQ(clip.frames(), bvh.frames) << file;
    double hips = 0.0;
    for (int t = 0; t < clip.frames(); ++t) hips += clip.trans[t].y() / clip.frames();
    shortest = std::min(shortest, leg);
    longest = std::max(longest, leg);
    lowest_hips = std::min(lowest_hips, hips);
    highest_hips = std::max(highest_hips, hips);
    ++per_skeleton[skeleton];
  }
  std::printf(
      "  cmu_general: leg %.3f-%.3f m (SMPL %.3f m), mean pelvis height per take %.2f-%.2f m\n",
      shortest, longest, smpl_leg_metres(), lowest_hips, highest_hips);
  for (const auto& [skeleton, n] : per_skeleton)
    std::printf("  cmu_general: %3d files %s\n", n, skeleton.c_str());
  EXPECT_EQ(per_skeleton["daz43"], 71);
  EXPECT_EQ(per_skeleton["cgspeed_mb31"], 53);
  EXPECT_EQ(per_skeleton["cmu_asf31"], 2);
}

TEST(BvhConventions, UnknownSkeletonListsWhatWasFound) {
  const Bvh bvh = read_bvh(std::string(DANCELM_FIXTURES) + "/crlf_tabs_scientific.bvh");
  try {
    bvh_to_clip(bvh);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("crlf_tabs_scientific.bvh"), std::string::npos) << message;
    EXPECT_NE(message.find("joints found: Hips, Chest, Leg"), std::string::npos) << message;
    EXPECT_NE(message.find("cgspeed_mb31 lacks"), std::string::npos) << message;
  }
  BvhClipOptions options;
  options.convention = "no_such_convention";
  EXPECT_THROW(bvh_to_clip(bvh, options), Error);
  options.convention = "daz43";
  EXPECT_THROW(bvh_to_clip(bvh, options), Error);
}

Clip random_clip(int frames, double fps, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  Clip clip = Clip::at_rest(frames, fps);
  for (int t = 0; t < frames; ++t) {
    clip.trans[t] = Vec3(uniform(rng), 0.9 + 0.1 * uniform(rng), uniform(rng));
    for (int j = 0; j < kSmplJointCount; ++j)
      clip.rotation(t, j) = Vec3(uniform(rng), uniform(rng), uniform(rng)).normalized() * 3.1 *
                            std::abs(uniform(rng));
  }
  return clip;
}

TEST(BvhConventions, WrittenClipReadsBackExactly) {
  const Clip clip = random_clip(40, 30.0, 21);
  const std::string path = ::testing::TempDir() + "/dancelm_round_trip.bvh";
  write_bvh(clip, path);
  const Bvh bvh = read_bvh(path);
  EXPECT_EQ(detect_bvh_convention(bvh.skeleton, path).name, "smpl");
  EXPECT_EQ(bvh_unit(bvh_convention("smpl"), bvh).label, "metres");
  const Clip back = read_bvh_clip(path);
  ASSERT_EQ(back.frames(), clip.frames());
  EXPECT_NEAR(back.fps, 30.0, 1e-9);
  double worst_rotation = 0.0, worst_trans = 0.0;
  for (int t = 0; t < clip.frames(); ++t) {
    worst_trans = std::max(worst_trans, (back.trans[t] - clip.trans[t]).cwiseAbs().maxCoeff());
    for (int j = 0; j < kSmplJointCount; ++j)
      worst_rotation = std::max(worst_rotation, (axis_angle_to_matrix(back.rotation(t, j)) -
                                                 axis_angle_to_matrix(clip.rotation(t, j)))
                                                    .cwiseAbs()
                                                    .maxCoeff());
  }
  std::printf("  write-then-read: max rotation matrix error %.3g, max translation error %.3g m\n",
              worst_rotation, worst_trans);
  EXPECT_LT(worst_rotation, 1e-5);
  EXPECT_LT(worst_trans, 1e-5);
  // The frame rate can be overridden per file (reinterpreting the frames, not resampling).
  const Clip at_60 = read_bvh_clip(path, 60.0);
  EXPECT_DOUBLE_EQ(at_60.fps, 60.0);
  EXPECT_EQ(at_60.frames(), clip.frames());
  EXPECT_THROW(read_bvh_clip(path, -5.0), Error);
  std::remove(path.c_str());
}

}  // namespace
}  // namespace dancelm
