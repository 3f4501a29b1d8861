"""Scenario: saves a scene for the batch script: an SMPL-named rig with a keyed prompt and
a left-arm gesture (common.build_scene), at the fps given."""

import bpy
import common

args = common.arguments()
addon = common.install_addon(args["zip"])
scene, obj = common.build_scene(addon, fps=args.get("fps", 30), prompt_end=24, control_end=60)
bpy.ops.wm.save_as_mainfile(filepath=args["blend"])
common.finish(args, {"saved": args["blend"], "action": obj.animation_data.action.name})
