// libFuzzer harness: the BVH reader, convention detection and conversion to a Clip, and the
// writer's text of any Clip it makes read back again.
//
// Input: the bytes of a BVH file. Seeds: the hierarchy and first frames of the shared CMU
// takes (every convention), the BVH fixtures, and SMPL-skeleton files from write_bvh
// (tests/fuzz/make_seeds.py); dictionary tests/fuzz/fuzz_bvh.dict.
#include <cmath>
#include <cstdint>
#include <string>

#include "bvh/bvh_clip.h"
#include "bvh/bvh_reader.h"
#include "bvh/bvh_writer.h"
#include "fuzz_support.h"

using namespace dancelm;

namespace {

const std::string kSource = "fuzz.bvh";

// write_bvh promises that its text reads back to the same Clip (1e-5); holds for any Clip
// the reader can produce.
void check_round_trip(const Clip& clip) {
  BvhClipOptions smpl;
  smpl.convention = "smpl";
  const Clip back = bvh_to_clip(parse_bvh(format_bvh(clip), "fuzz.out.bvh"), smpl);
  if (back.frames() != clip.frames())
    fuzz::finding("the written BVH reads back with another frame count");
  for (int t = 0; t < clip.frames(); ++t) {
    const double scale = 1.0 + clip.trans[t].cwiseAbs().maxCoeff();
    if ((back.trans[t] - clip.trans[t]).cwiseAbs().maxCoeff() > 1e-9 * scale)
      fuzz::finding("the written BVH reads back with another root translation at frame " +
                    std::to_string(t));
    for (int j = 0; j < kSmplJointCount; ++j) {
      const Mat3 a = axis_angle_to_matrix(clip.rotation(t, j));
      const Mat3 b = axis_angle_to_matrix(back.rotation(t, j));
      if ((a - b).cwiseAbs().maxCoeff() > 1e-5)
        fuzz::finding("the written BVH reads back with another rotation at frame " +
                      std::to_string(t) + ", joint " + std::to_string(j));
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  Bvh bvh;
  try {
    bvh = parse_bvh(text, kSource);
  } catch (const Error& e) {
    fuzz::expect_message_starts_with(e, kSource);
    return 0;
  }
  if (bvh.frames > 0) {
    bvh_world_pose(bvh, 0);
    bvh_world_pose(bvh, bvh.frames - 1);
  }
  Clip clip;
  try {
    clip = bvh_to_clip(bvh);
  } catch (const Error& e) {
    fuzz::expect_message_starts_with(e, kSource);
    return 0;
  }
  check_round_trip(clip);
  return 0;
}
