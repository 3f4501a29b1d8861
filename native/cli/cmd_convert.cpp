// dancelm convert IN.bvh OUT.bvh [--fps N] [--source-fps N] [--convention NAME] [--map FILE]:
// a BVH of any humanoid skeleton onto the SMPL skeleton, through the mapping engine.
#include <cstdio>

#include "args.h"
#include "base/error.h"
#include "base/output_path.h"
#include "bvh/bvh_clip.h"
#include "bvh/bvh_writer.h"
#include "command.h"

namespace dancelm::cli {

namespace {

double positive(const Args& args, const std::string& name) {
  const double value = args.get_double(name, 0.0);
  if (!(value > 0.0)) throw Error("--" + name + " must be a positive number of frames per second");
  return value;
}

int run_convert(const std::vector<std::string>& argv) {
  Args args(argv, {"fps", "source-fps", "convention", "map"}, {"quiet"});
  args.expect_positional(2, "IN.bvh OUT.bvh");
  const std::string& in = args.positional()[0];
  const std::string& out = args.positional()[1];

  check_output_file(out);  // before the reading and the conversion
  const Bvh bvh = read_bvh(in);
  BvhClipOptions options;
  if (args.has("source-fps")) options.fps = positive(args, "source-fps");
  options.convention = args.get("convention");
  options.map_file = args.get("map");
  const SkeletonMap map = bvh_skeleton_map(bvh, options);
  const std::string skeleton = map.method == "convention" ? map.profile + " skeleton"
                               : map.method == "file"     ? "mapped by " + options.map_file
                                                          : std::string("mapped by structure");
  for (const auto& warning : map.warnings)
    std::fprintf(stderr, "%s: %s\n", in.c_str(), warning.c_str());
  Clip clip = bvh_to_clip(bvh, options);
  const double source_fps = clip.fps;
  if (args.has("fps")) clip = resample(clip, positive(args, "fps"));
  write_bvh(clip, out);
  if (!args.flag("quiet"))
    std::printf("%s: %s, %d frames at %g fps, unit %s -> %s: SMPL skeleton, %d frames at %g fps\n",
                in.c_str(), skeleton.c_str(), bvh.frames, source_fps, map.frame.unit_label.c_str(),
                out.c_str(), clip.frames(), clip.fps);
  return 0;
}

}  // namespace

Command convert_command() {
  return {
      "convert", "convert a BVH file of any supported skeleton onto the SMPL skeleton",
      "usage: dancelm convert IN.bvh OUT.bvh [--fps N] [--source-fps N] [--convention NAME] "
      "[--map FILE.json] [--quiet]\n"
      "\n"
      "Reads IN.bvh, maps its skeleton onto SMPL's 24 joints (joint names, rest-pose\n"
      "alignment, units to metres) and writes OUT.bvh on the SMPL skeleton: joints\n"
      "named as SMPL (pelvis, left_hip, ...), metres, the root with six channels and\n"
      "every other joint with three (Zrotation Yrotation Xrotation). OUT.bvh is\n"
      "written to a temporary name and renamed into place.\n"
      "\n"
      "The mapping engine maps the skeleton: a known convention by its joint names,\n"
      "else any humanoid by its hierarchy and rest pose (hands, feet and head by\n"
      "name; sides, axes and unit from the rest pose). Conventions:\n"
      "  cgspeed_mb31   CMU cgspeed MotionBuilder-friendly, 31 joints (e.g. 05_20_cgspeed-mb.bvh)\n"
      "  cgspeed_max31  CMU cgspeed 3dsMax-friendly, 31 joints (e.g. 94_01_cgspeed-max.bvh)\n"
      "  cmu_asf31      CMU's own ASF joint names, 31 joints (e.g. cmu_general/16_01.bvh)\n"
      "  daz43          Daz/SecondLife, 43 joints (e.g. 60_01_scaled.bvh)\n"
      "  smpl           SMPL-named, as this command and write_bvh write it\n"
      "\n"
      "options:\n"
      "  --fps N            resample the output to N frames per second (slerp for\n"
      "                     rotations, linear for translation); default: keep the\n"
      "                     input's frame rate\n"
      "  --source-fps N     the frame rate the input really has, overriding its\n"
      "                     'Frame Time' (some CMU takes say 120 but are 60)\n"
      "  --convention NAME  use this skeleton convention instead of detecting it\n"
      "  --map FILE.json    map the joints as this rig map says (docs/FORMAT.md,\n"
      "                     Rig maps); axes and unit from the rest pose unless given\n"
      "  --quiet            print nothing on success\n"
      "\n"
      "Errors (unreadable, truncated or malformed BVH, a skeleton that is not a\n"
      "humanoid: the message names what is missing) print one\n"
      "line naming the file and exit with code 2.",
      &run_convert};
}

}  // namespace dancelm::cli
