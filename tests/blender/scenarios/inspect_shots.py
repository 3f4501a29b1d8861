"""Scenario: opens each .blend a batch wrote and reports its armature's assigned action, the
actions in the file and the generation's metadata (one Blender launch for all of them)."""

import bpy
import common

args = common.arguments()
found = {}
for shot, (blend, armature) in args["blends"].items():
    bpy.ops.wm.open_mainfile(filepath=blend)
    action = bpy.data.objects[armature].animation_data.action
    info = action.get("dancelm")
    info = info.to_dict() if hasattr(info, "to_dict") else dict(info or {})
    found[shot] = {
        "assigned": action.name,
        "actions": sorted(a.name for a in bpy.data.actions),
        "metadata": {
            k: list(v) if hasattr(v, "__len__") and not isinstance(v, str) else v
            for k, v in info.items()
        },
    }
common.finish(args, found)
