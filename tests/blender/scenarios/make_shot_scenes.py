"""Scenario: saves the scenes of a shot list (scripts/batch.py): an SMPL-named rig with a
keyed prompt and a left-arm gesture (common.build_scene), and a Mixamo-named rig (T-pose,
random bone rolls) keyed the same way on its own bones. Both at 30 fps, prompt 1..24."""

import math
import random

import bpy
import common
import retarget_rigs as rigs

PROMPT_END, CONTROL_END = 24, 60

args = common.arguments()
addon = common.install_addon(args["zip"])
scene, smpl = common.build_scene(addon, fps=30, prompt_end=PROMPT_END, control_end=CONTROL_END)
bpy.ops.wm.save_as_mainfile(filepath=args["smpl"])
result = {
    "smpl": {
        "blend": args["smpl"],
        "armature": smpl.name,
        "action": smpl.animation_data.action.name,
    }
}

# The same file, the SMPL rig replaced by a Mixamo-named one.
action = smpl.animation_data.action
data = smpl.data
bpy.data.objects.remove(smpl)
bpy.data.armatures.remove(data)
bpy.data.actions.remove(action)
mix = rigs.mixamo(addon, "Mixamo", random.Random(3))
bones = addon.mapping_store.mapping_for_object(mix).bones
mix.animation_data_create()
mix.animation_data.action = bpy.data.actions.new("Mixamo.prompt")
pose = mix.pose.bones
for f in range(1, PROMPT_END + 1, 4):
    s = math.sin(f / 6.0)
    pose[bones["pelvis"]].location = (0.05 * s, 0.02 * s, 0.03 * s)
    pose[bones["pelvis"]].keyframe_insert("location", frame=f)
    for k, joint in enumerate(("pelvis", "spine3", "right_shoulder", "right_elbow", "left_knee")):
        common.key_rotation(pose[bones[joint]], f, common.rot("XYZ"[k % 3], 0.15 * s * (1 + k % 2)))
for f in range(1, CONTROL_END + 1, 6):
    a = 0.9 * math.sin(f / 9.0)
    common.key_rotation(pose[bones["left_shoulder"]], f, common.rot("Y", 0.6 * a))
    common.key_rotation(pose[bones["left_elbow"]], f, common.rot("Z", 0.3 + 0.5 * a))
bpy.ops.wm.save_as_mainfile(filepath=args["mixamo"])
result["mixamo"] = {
    "blend": args["mixamo"],
    "armature": mix.name,
    "action": "Mixamo.prompt",
    "bones": dict(bones),
}
common.finish(args, result)
