"""Scenario: opens the .blend the batch script wrote and reports its actions and keys."""

import bpy
import common

args = common.arguments()
bpy.ops.wm.open_mainfile(filepath=args["blend"])
obj = bpy.data.objects[args["armature"]]
action = obj.animation_data.action
info = action.get("dancelm")
common.finish(
    args,
    {
        "assigned": action.name,
        "actions": sorted(a.name for a in bpy.data.actions),
        "generated": list(info["generated"]) if info else None,
        "fake_user": action.use_fake_user,
        "source_kept": "dancelm_source_action" in action.keys()
        and action["dancelm_source_action"] is not None,
    },
)
