"""Scenario: each kind of bad input to dancelm.generate_continuation must end in an error
report naming the problem, with nothing in the file changed."""

import json
import os

import bpy
import common

args = common.arguments()
addon = common.install_addon(args["zip"])
scene, good = common.build_scene(addon, fps=30, prompt_end=24, control_end=72, name="Armature")

plain = bpy.data.objects.new("Plain", bpy.data.armatures.new("Plain"))
scene.collection.objects.link(plain)
bpy.context.view_layer.objects.active = plain
bpy.ops.object.mode_set(mode="EDIT")
for n, z in (("Bone", 0.0), ("Bone.001", 1.0)):
    b = plain.data.edit_bones.new(n)
    b.head, b.tail = (0, 0, z), (0, 0, z + 1)
bpy.ops.object.mode_set(mode="OBJECT")

_, no_elbow = common.build_scene(addon, name="NoElbow")
no_elbow.data.bones["left_elbow"].name = "forearm_x"

_, nan_rig = common.build_scene(addon, name="NaNRig")
for fc in addon.action_compat.action_fcurves(nan_rig.animation_data.action, nan_rig):
    if "left_shoulder" in fc.data_path and fc.array_index == 1:
        fc.keyframe_points[1].co = (fc.keyframe_points[1].co[0], float("nan"))
        break

unkeyed = addon.smpl_rig.create_smpl_armature("Unkeyed")
bpy.ops.object.mode_set(mode="OBJECT")
bpy.ops.mesh.primitive_cube_add()
bpy.context.object.name = "Cube"

garbage = os.path.join(os.path.dirname(args["result"]), "garbage.safetensors")
with open(garbage, "wb") as f:
    f.write(b"\x10\x00\x00\x00\x00\x00\x00\x00{not json at all")


def state():
    out = {
        "objects": sorted(o.name for o in bpy.data.objects),
        "actions": sorted(a.name for a in bpy.data.actions),
        "frame": scene.frame_current,
        "range": (scene.frame_start, scene.frame_end),
    }
    for o in bpy.data.objects:
        ad = o.animation_data
        out["assigned:" + o.name] = (
            ad.action.name if ad is not None and ad.action is not None else None
        )
    for a in bpy.data.actions:
        users = [o for o in bpy.data.objects if o.animation_data and o.animation_data.action == a]
        out["action:" + a.name] = common.action_snapshot(addon, a, users[0] if users else None)
        out["fake:" + a.name] = a.use_fake_user
    return json.dumps(out, sort_keys=True)  # a string, so NaN keys compare equal to themselves


base = dict(
    armature="Armature",
    frames=24,
    controlled="left_shoulder,left_elbow",
    genre="salsa",
    model_path=args["model"],
    threads=1,
)
cases = {
    "no_armature": dict(base, armature=""),
    "missing_object": dict(base, armature="Nope"),
    "not_an_armature": dict(base, armature="Cube"),
    "no_matching_bones": dict(base, armature="Plain"),
    "controlled_bone_missing": dict(base, armature="NoElbow"),
    "unknown_controlled_joint": dict(base, controlled="left_wing"),
    "no_action": dict(base, armature="Unkeyed", controlled=""),
    "empty_range": dict(base, prompt_start=20, prompt_end=10),
    "zero_frames": dict(base, frames=0),
    "nan_keys": dict(base, armature="NaNRig"),
    "model_fails_to_load": dict(base, model_path=garbage),
    "model_missing": dict(base, model_path=garbage + ".missing"),
    "unknown_genre": dict(base, genre="polka"),
    "unknown_dancer": dict(base, dancer="nobody"),
    "bvh_folder_missing": dict(base, bvh_out=os.path.join(garbage + ".dir", "x.bvh")),
    # Sampling settings are checked by the native module; its errors come back as they are.
    "top_p_zero": dict(base, top_p=0.0),
    "negative_temperature": dict(base, temperature=-0.5),
    "too_many_variations": dict(base, variations=65),
}
result = {}
for name, props in cases.items():
    before = state()
    try:
        ret = bpy.ops.dancelm.generate_continuation(**props)
        outcome = {"raised": False, "ret": sorted(ret), "message": ""}
    except RuntimeError as e:
        outcome = {"raised": True, "message": str(e)}
    outcome["unchanged"] = state() == before
    result[name] = outcome

# The same operator on the good rig still works afterwards (the failures left no state).
ret = bpy.ops.dancelm.generate_continuation(**base)
result["good_after"] = {"ret": sorted(ret), "actions": sorted(a.name for a in bpy.data.actions)}
# Temperature 0 is the native sampler's greedy choice, not an error.
greedy = bpy.ops.dancelm.generate_continuation(**dict(base, temperature=0.0))
result["greedy"] = {"ret": sorted(greedy)}
common.finish(args, result)
