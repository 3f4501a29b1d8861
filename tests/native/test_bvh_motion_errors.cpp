// Every error of the BVH reader's MOTION section, message by message: each names the file,
// the line and what was expected (or the limit that was passed), in exactly these words.
#include <gtest/gtest.h>

#include <string>

#include "bvh/bvh_reader.h"
#include "error_of.h"

namespace dancelm {
namespace {

// One root joint with `channels` rotation channels (0 or 3), then `motion`.
std::string one_joint_bvh(int channels, const std::string& motion) {
  return "HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS " + std::to_string(channels) +
         (channels ? " Xrotation Yrotation Zrotation" : "") + "\n}\n" + motion;
}

// A chain of `joints` joints without channels, then `motion`.
std::string chain_bvh(int joints, const std::string& motion) {
  std::string text = "HIERARCHY\nROOT j0\n{\n OFFSET 0 0 0\n CHANNELS 0\n";
  for (int j = 1; j < joints; ++j)
    text += "JOINT j" + std::to_string(j) + "\n{\n OFFSET 0 1 0\n CHANNELS 0\n";
  for (int j = 0; j < joints; ++j) text += "}\n";
  return text + motion;
}

std::string message_of(const std::string& text) {
  return error_of([&] { parse_bvh(text, "t.bvh"); });
}

TEST(BvhMotionErrors, TheFrameCountHeader) {
  EXPECT_EQ(message_of(one_joint_bvh(3, "MOTION\nFrame: 2\n")),
            "t.bvh:8: expected 'Frames:', found 'Frame:'");
  EXPECT_EQ(message_of(one_joint_bvh(3, "MOTION\nFrames: -1\n")),
            "t.bvh:8: expected a frame count of 0 or more, found '-1'");
  EXPECT_EQ(message_of(one_joint_bvh(3, "MOTION\nFrames: 1000001\n")),
            "t.bvh:8: 'Frames: 1000001' is more than the 1000000 frames dancelm reads from one "
            "file (2.3 hours at 120 fps); cut the take into parts");
  EXPECT_EQ(message_of(chain_bvh(11, "MOTION\nFrames: 1000000\n")),
            "t.bvh:58: 'Frames: 1000000' of 11 joints makes 11000000 poses, more than the "
            "10000000 (frames x joints) dancelm reads from one file; cut the take into parts");
}

TEST(BvhMotionErrors, TheFrameTimeHeader) {
  EXPECT_EQ(message_of(one_joint_bvh(3, "MOTION\nFrames: 1\nFrame Tim: 0.1\n0 0 0\n")),
            "t.bvh:9: expected 'Frame Time:', found 'Frame Tim:'");
  EXPECT_EQ(message_of(one_joint_bvh(3, "MOTION\nFrames: 1\nFrame Time: 0\n0 0 0\n")),
            "t.bvh:9: expected a positive frame time, found '0.000000'");
}

TEST(BvhMotionErrors, CountsTheRestOfTheFileCannotHold) {
  EXPECT_EQ(message_of(one_joint_bvh(3, "MOTION\nFrames: 100\nFrame Time: 0.1\n0 0 0\n")),
            "t.bvh:9: the file is truncated: 'Frames: 100' needs 300 values (3 per frame), more "
            "than the rest of the file can hold");
  EXPECT_EQ(message_of(one_joint_bvh(0, "MOTION\nFrames: 100\nFrame Time: 0.1\n")),
            "t.bvh:9: the file is truncated: 'Frames: 100' needs a line per frame, more than the "
            "rest of the file holds");
}

TEST(BvhMotionErrors, FramesWithTheWrongValues) {
  const std::string head = "MOTION\nFrames: 2\nFrame Time: 0.1\n";
  EXPECT_EQ(message_of(one_joint_bvh(3, head + "0 0 0\n0 0 0 0\n")),
            "t.bvh:11: expected 3 values in frame 1, found more");
  EXPECT_EQ(message_of(one_joint_bvh(3, head + "0 0 0\n0 0\n")),
            "t.bvh:11: expected 3 values in frame 1, found 2");
  EXPECT_EQ(message_of(one_joint_bvh(3, head + "0 nan 0\n0 0 0\n")),
            "t.bvh:10: expected a finite number as value 2 of frame 0, found 'nan'");
  EXPECT_EQ(message_of(one_joint_bvh(3, head + "0 0 0\n0 0 0\n1 2 3\n")),
            "t.bvh:12: expected end of file after 2 frames (as 'Frames:' says), found more data "
            "'1'");
  EXPECT_EQ(message_of(one_joint_bvh(3, "MOTION\nFrames: 3\nFrame Time: 0.1\n0 0 0\n0 0 0\n\n")),
            "t.bvh:12: the file is truncated: expected 3 frames (as 'Frames:' says), found 2");
}

}  // namespace
}  // namespace dancelm
