// BVH reader and writer: parser edge cases on small self-made fixtures (CRLF, tabs,
// scientific notation, per-joint channel orders, End Sites), errors for truncated and
// malformed files, and the writer's text read back by the parser.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "base/error.h"
#include "base/output_path.h"
#include "bvh/bvh_reader.h"
#include "bvh/bvh_writer.h"
#include "error_of.h"

namespace dancelm {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

std::string fixture(const std::string& name) { return std::string(DANCELM_FIXTURES) + "/" + name; }

std::string two_joint_bvh(const std::string& motion) {
  return "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition "
         "Zrotation Yrotation Xrotation\n"
         " JOINT Spine\n {\n  OFFSET 0 10 0\n  CHANNELS 3 Zrotation Yrotation Xrotation\n  End "
         "Site\n  {\n   OFFSET 0 5 0\n  }\n }\n}\n" +
         motion;
}

void expect_near(const Mat3& a, const Mat3& b, double tolerance = 1e-12) {
  EXPECT_LT((a - b).cwiseAbs().maxCoeff(), tolerance) << "\n" << a << "\nvs\n" << b;
}

TEST(BvhReader, ReadsCrlfTabsScientificNotationAndPerJointChannelOrders) {
  const Bvh bvh = read_bvh(fixture("crlf_tabs_scientific.bvh"));
  ASSERT_EQ(bvh.joints(), 3);
  EXPECT_EQ(bvh.skeleton.names, (std::vector<std::string>{"Hips", "Chest", "Leg"}));
  EXPECT_EQ(bvh.skeleton.parents, (std::vector<int>{-1, 0, 0}));
  EXPECT_NEAR(bvh.skeleton.offsets[1].y(), 10.0, 1e-12);
  EXPECT_NEAR(bvh.skeleton.offsets[1].z(), -0.5, 1e-12);
  ASSERT_EQ(bvh.channels[0].size(), 6u);
  EXPECT_EQ(bvh.channels[0][3], BvhChannel::Zrotation);
  EXPECT_EQ(bvh.channels[0][4], BvhChannel::Xrotation);
  EXPECT_EQ(bvh.channels[1][0], BvhChannel::Yrotation);
  EXPECT_EQ(bvh.channels[2][1], BvhChannel::Zrotation);
  ASSERT_EQ(bvh.end_sites[1].size(), 1u);
  EXPECT_NEAR(bvh.end_sites[1][0].y(), 2.5, 1e-12);
  EXPECT_NEAR(bvh.end_sites[2][0].z(), 1.0, 1e-12);
  EXPECT_TRUE(bvh.end_sites[0].empty());
  EXPECT_EQ(bvh.frames, 2);
  EXPECT_NEAR(bvh.frame_time, 3.3333333e-02, 1e-15);

  EXPECT_LT((bvh.root_position(0) - Vec3(15, 2, -3)).norm(), 1e-12);
  EXPECT_LT((bvh.root_position(1) - Vec3(-1, 0.25, 3)).norm(), 1e-12);
  // Rotation channels apply in the order listed, each joint with its own order.
  expect_near(bvh.rotation(0, 0), euler_to_matrix(Vec3(90, 0, 0) * kDeg, "ZXY"));
  expect_near(bvh.rotation(0, 1), euler_to_matrix(Vec3(10, 20, 30) * kDeg, "YXZ"));
  expect_near(bvh.rotation(1, 0), euler_to_matrix(Vec3(0, 45, 30) * kDeg, "ZXY"));
  expect_near(bvh.rotation(1, 1), euler_to_matrix(Vec3(10, -20, 30) * kDeg, "YXZ"));
  expect_near(bvh.rotation(1, 2), euler_to_matrix(Vec3(5, -6, 7) * kDeg, "XZY"));

  // The file's own forward kinematics: the Leg joint hangs off the rotated root.
  const WorldPose pose = bvh_world_pose(bvh, 0);
  const Vec3 leg = Vec3(15, 2, -3) + euler_to_matrix(Vec3(90, 0, 0) * kDeg, "ZXY") * Vec3(3, -4, 0);
  EXPECT_LT((pose.positions[2] - leg).norm(), 1e-12);
}

TEST(BvhReader, AcceptsSpacesOrTabsAfterFramesAndFrameTime) {
  for (const std::string header : {"Frames: 1\nFrame Time: 0.5\n", "Frames:\t1\nFrame Time:\t0.5\n",
                                   "Frames :   1\r\nFrame   Time :\t.5\r\n"}) {
    const Bvh bvh = parse_bvh(two_joint_bvh("MOTION\n" + header + "1 2 3 0 0 0 0 0 0\n"), "inline");
    EXPECT_EQ(bvh.frames, 1) << header;
    EXPECT_DOUBLE_EQ(bvh.fps(), 2.0) << header;
  }
}

TEST(BvhReader, JointsWithFewerRotationChannelsAndPositionChannels) {
  const std::string text =
      "HIERARCHY\nROOT A\n{\nOFFSET 1 2 3\nCHANNELS 3 Xposition Yposition Zposition\nJOINT "
      "B\n{\nOFFSET 0 1 0\n"
      "CHANNELS 4 Yrotation Xposition Yposition Zposition\nJOINT C\n{\nOFFSET 0 1 0\nCHANNELS "
      "0\nEnd Site\n{\nOFFSET 0 1 0\n}\n}\n}\n}\n"
      "MOTION\nFrames: 1\nFrame Time: 0.1\n10 20 30 90 0.5 0 0\n";
  const Bvh bvh = parse_bvh(text, "inline");
  // Position channels add to the offset (the root's offset plus its position channels).
  EXPECT_LT((bvh.root_position(0) - Vec3(11, 22, 33)).norm(), 1e-12);
  EXPECT_LT((bvh.translation(0, 1) - Vec3(0.5, 1, 0)).norm(), 1e-12);
  expect_near(bvh.rotation(0, 1), euler_to_matrix(Vec3(90, 0, 0) * kDeg, "YXZ"));
  expect_near(bvh.rotation(0, 2), Mat3::Identity());
}

TEST(BvhReader, TruncatedFrameNamesFileLineAndCounts) {
  const std::string message = error_of([] { read_bvh(fixture("truncated_frame.bvh")); });
  EXPECT_NE(message.find("truncated_frame.bvh:21:"), std::string::npos) << message;
  EXPECT_NE(message.find("expected 9 values in frame 2, found 5"), std::string::npos) << message;
}

TEST(BvhReader, TruncatedHierarchyNamesFileAndWhatWasExpected) {
  const std::string message = error_of([] { read_bvh(fixture("truncated_hierarchy.bvh")); });
  EXPECT_NE(message.find("truncated_hierarchy.bvh:"), std::string::npos) << message;
  EXPECT_NE(message.find("OFFSET value 3 of 3 of joint 'Spine'"), std::string::npos) << message;
  EXPECT_NE(message.find("end of file"), std::string::npos) << message;
}

TEST(BvhReader, MissingFramesAreAnError) {
  const std::string message = error_of([] {
    parse_bvh(
        two_joint_bvh("MOTION\nFrames: 3\nFrame Time: 0.1\n0 0 0 0 0 0 0 0 0\n0 0 0 0 0 0 0 0 0\n"),
        "short.bvh");
  });
  EXPECT_NE(message.find("short.bvh:"), std::string::npos) << message;
  EXPECT_NE(message.find("expected 3 frames"), std::string::npos) << message;
  EXPECT_NE(message.find("found 2"), std::string::npos) << message;
}

TEST(BvhReader, HugeFrameCountIsRefusedBeforeAllocating) {
  for (const std::string count : {"2000000000", "99999999"}) {
    const std::string message = error_of([&] {
      parse_bvh(
          two_joint_bvh("MOTION\nFrames: " + count + "\nFrame Time: 0.1\n0 0 0 0 0 0 0 0 0\n"),
          "huge.bvh");
    });
    EXPECT_NE(message.find("huge.bvh:"), std::string::npos) << message;
  }
}

struct MalformedCase {
  std::string label;
  std::string text;
  std::string expected_in_message;
};

TEST(BvhReader, MalformedFilesGiveErrorsNamingTheProblem) {
  const std::string good_motion = "MOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0 0 0 0 0 0 0\n";
  const std::vector<MalformedCase> cases = {
      {"empty", "", "HIERARCHY"},
      {"no root", "HIERARCHY\nJOINT A\n", "ROOT"},
      {"bad channel",
       "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 3 Xrotation Wrotation Zrotation\n}\n",
       "channel 2 of 3 of joint 'A'"},
      {"seven channels", "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 7 Xrotation\n}\n",
       "from 0 to 6"},
      {"negative channels", "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS -1\n}\n", "from 0 to 6"},
      {"repeated channel",
       "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 2 Xrotation Xrotation\n}\n",
       "each channel once"},
      {"nan offset", "HIERARCHY\nROOT A\n{\nOFFSET 0 nan 0\nCHANNELS 0\n}\n", "finite number"},
      {"inf offset", "HIERARCHY\nROOT A\n{\nOFFSET 0 1e999 0\nCHANNELS 0\n}\n", "finite number"},
      {"duplicate joint",
       "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 0\nJOINT A\n{\nOFFSET 0 0 0\nCHANNELS "
       "0\n}\n}\n",
       "not used before"},
      {"unknown keyword", "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 0\nBONE B\n}\n",
       "JOINT, End Site or '}'"},
      {"missing motion", two_joint_bvh(""), "MOTION"},
      {"missing frames", two_joint_bvh("MOTION\nFrame Time: 0.1\n"), "Frames:"},
      {"missing frame time", two_joint_bvh("MOTION\nFrames: 1\n0 0 0 0 0 0 0 0 0\n"),
       "Frame Time:"},
      {"zero frame time", two_joint_bvh("MOTION\nFrames: 1\nFrame Time: 0\n0 0 0 0 0 0 0 0 0\n"),
       "positive frame time"},
      {"negative frames", two_joint_bvh("MOTION\nFrames: -4\nFrame Time: 0.1\n"), "frame count"},
      {"nan value", two_joint_bvh("MOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0 0 nan 0 0 0 0\n"),
       "value 5 of frame 0"},
      {"word value", two_joint_bvh("MOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0 0 x 0 0 0 0\n"),
       "found 'x'"},
      {"long frame", two_joint_bvh("MOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0 0 0 0 0 0 0 0\n"),
       "found more"},
      {"extra frame", two_joint_bvh(good_motion + "0 0 0 0 0 0 0 0 0\n"), "after 1 frames"},
      {"unclosed end site",
       "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 0\nEnd Site\n{\nOFFSET 0 1 0\nJOINT B\n",
       "closing the End Site"},
  };
  for (const auto& c : cases) {
    const std::string message = error_of([&] { parse_bvh(c.text, "bad.bvh"); });
    EXPECT_EQ(message.rfind("bad.bvh:", 0), 0u) << c.label << ": " << message;
    EXPECT_NE(message.find(c.expected_in_message), std::string::npos) << c.label << ": " << message;
  }
}

TEST(BvhReader, UnreadableFileNamesIt) {
  const std::string message = error_of([] { read_bvh("/nonexistent/dir/take.bvh"); });
  EXPECT_NE(message.find("/nonexistent/dir/take.bvh"), std::string::npos) << message;
}

Clip random_clip(int frames, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  Clip clip = Clip::at_rest(frames, 30.0);
  for (int t = 0; t < frames; ++t) {
    clip.trans[t] = Vec3(uniform(rng), 0.9 + 0.1 * uniform(rng), uniform(rng));
    for (int j = 0; j < kSmplJointCount; ++j) {
      Vec3 axis(uniform(rng), uniform(rng), uniform(rng));
      clip.rotation(t, j) = axis.normalized() * (3.1 * std::abs(uniform(rng)));
    }
  }
  return clip;
}

TEST(BvhWriter, WritesSmplNamesAndChannelsAndReadsBackExactly) {
  Clip clip = random_clip(20, 7);
  // Gimbal lock of the ZYX order (Y = +-90 degrees) must round-trip too.
  clip.rotation(3, 5) = Vec3(0, 1, 0) * (90.0 * kDeg);
  clip.rotation(4, 0) = Vec3(0, -1, 0) * (90.0 * kDeg);
  clip.rotation(5, 7) = Vec3(0.3, 1, 0.2).normalized() * 3.14159265358979;
  const Bvh bvh = parse_bvh(format_bvh(clip), "written.bvh");
  ASSERT_EQ(bvh.joints(), kSmplJointCount);
  ASSERT_EQ(bvh.frames, clip.frames());
  EXPECT_NEAR(bvh.fps(), 30.0, 1e-9);
  const Skeleton& smpl = smpl_skeleton();
  for (int j = 0; j < bvh.joints(); ++j) {
    const int s = smpl.find(bvh.skeleton.names[j]);
    ASSERT_GE(s, 0) << bvh.skeleton.names[j];
    EXPECT_EQ(bvh.channels[j].size(), j == 0 ? 6u : 3u);
    const int parent = bvh.skeleton.parents[j];
    EXPECT_EQ(parent < 0 ? -1 : smpl.find(bvh.skeleton.names[parent]), smpl.parents[s]);
    if (j > 0) {
      EXPECT_LT((bvh.skeleton.offsets[j] - smpl.offsets[s]).norm(), 1e-10);
    }
    EXPECT_EQ(bvh.end_sites[j].size(), smpl.children(s).empty() ? 1u : 0u);
  }
  double worst = 0.0;
  for (int t = 0; t < clip.frames(); ++t) {
    EXPECT_LT((bvh.root_position(t) - clip.trans[t]).norm(), 1e-10);
    for (int j = 0; j < bvh.joints(); ++j) {
      const int s = smpl.find(bvh.skeleton.names[j]);
      worst = std::max(
          worst,
          (bvh.rotation(t, j) - axis_angle_to_matrix(clip.rotation(t, s))).cwiseAbs().maxCoeff());
    }
  }
  EXPECT_LT(worst, 1e-9);
}

TEST(BvhWriter, WritesFileThroughTemporaryNameAndRefusesBadClip) {
  const std::string path = ::testing::TempDir() + "/dancelm_writer_test.bvh";
  write_bvh(random_clip(3, 1), path);
  EXPECT_EQ(read_bvh(path).frames, 3);
  EXPECT_NE(error_of([&] { read_bvh(temporary_name(path)); }), "");  // the temporary is gone
  std::remove(path.c_str());

  Clip bad = random_clip(2, 2);
  bad.rotation(1, 4) = Vec3(std::nan(""), 0, 0);
  EXPECT_NE(error_of([&] { write_bvh(bad, path); }), "");
  EXPECT_NE(error_of([&] {
              write_bvh(random_clip(1, 3), "/nonexistent/dir/out.bvh");
            }).find("/nonexistent/dir/out.bvh"),
            std::string::npos);
}

}  // namespace
}  // namespace dancelm
