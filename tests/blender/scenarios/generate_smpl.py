"""Scenario: install the add-on from its zip, key an SMPL-named rig (prompt + a left-arm
gesture), generate a continuation with the arms controlled, and report what the new
actions hold, whether the controlled joints come back exactly as keyed, whether the source
action and the frames before the continuation are untouched, and what undo restores."""

import math

import bpy
import common
import numpy as np

args = common.arguments()
addon = common.install_addon(args["zip"])
result = {"blender": bpy.app.version_string, "addon_file": addon.__file__}
dn = addon.native_loader.native()
result["native_file"] = dn.__file__

fps = args["fps"]
frames = args["frames"]
scene, obj = common.build_scene(addon, fps=fps, prompt_end=24, control_end=24 + frames)
source = obj.animation_data.action
source_name = source.name
obj_name = obj.name  # Python references do not survive undo steps: look up by name
before = common.action_snapshot(addon, source, obj)
bpy.ops.ed.undo_push(message="before DanceLM")

# 'EXEC_DEFAULT', True: called as the UI does, with the operator's own undo push.
ret = bpy.ops.dancelm.generate_continuation(
    "EXEC_DEFAULT",
    True,
    armature=obj_name,
    frames=frames,
    controlled=",".join(common.CONTROLLED),
    genre="salsa",
    seed=3,
    variations=args["variations"],
    model_path=args["model"],
    threads=1,
    bvh_out=args["bvh"],
)
result["ret"] = sorted(ret)
obj = bpy.data.objects[obj_name]
new = obj.animation_data.action
source = bpy.data.actions[source_name]
result["assigned"] = new.name
result["actions"] = sorted(a.name for a in bpy.data.actions)
result["fake_users"] = {a.name: a.use_fake_user for a in bpy.data.actions}
result["source_unchanged"] = common.action_snapshot(addon, source, obj) == before
result["metadata"] = (
    new["dancelm"].to_dict() if hasattr(new["dancelm"], "to_dict") else dict(new["dancelm"])
)

# Keys over the generated range on every mapped bone (rotation in its own mode) and the root.
gen = list(range(25, 25 + frames))
mapping = addon.mapping.detect([b.name for b in obj.data.bones])
fcurves = {
    (fc.data_path, fc.array_index): fc for fc in addon.action_compat.action_fcurves(new, obj)
}
missing_keys = common.unkeyed_channels(
    addon, obj, new, list(mapping.bones.values()), [mapping.bones["pelvis"]], gen
)
result["mapped_bones"] = len(mapping.bones)
result["missing_keys"] = missing_keys

# Controlled joints come back exactly as keyed: the keys written are the values the source
# action has on those frames, channel by channel (no quantization, whatever the scene fps).
tok = addon.models.load(args["model"]).tokenizer
spec = __import__("json").loads(tok.spec_json())
half_bins = {c["name"]: (c["hi"] - c["lo"]) / spec["bins"] / 2 for c in spec["channels"]}
src_curves = {
    (fc.data_path, fc.array_index): fc for fc in addon.action_compat.action_fcurves(source, obj)
}
result["controlled"] = {}
for joint in common.CONTROLLED:
    a = common.local_matrices(addon, obj, source, joint, gen)
    b = common.local_matrices(addon, obj, new, joint, gen)
    err = common.angle_between(a, b)
    bound = math.degrees(math.sqrt(sum(half_bins[f"{joint}.{x}"] ** 2 for x in "xyz")))
    attr, count = addon.rig_io.rotation_path(obj.pose.bones[joint])
    path = addon.rig_io.bone_path(joint, attr)
    keys_diff = max(
        abs(fcurves[(path, i)].evaluate(f) - src_curves[(path, i)].evaluate(f))
        for i in range(count)
        for f in gen
    )
    result["controlled"][joint] = {
        "max_deg": float(err.max()),
        "mean_deg": float(err.mean()),
        "quantization_bound_deg": bound,
        "keys_max_abs_diff": float(keys_diff),
        "mode": obj.pose.bones[joint].rotation_mode,
    }
# An uncontrolled joint is generated, not copied: it must differ from its input somewhere.
a = common.local_matrices(addon, obj, source, "right_knee", gen)
b = common.local_matrices(addon, obj, new, "right_knee", gen)
result["right_knee_max_change_deg"] = float(common.angle_between(a, b).max())

# Frames up to the prompt's end evaluate exactly as in the source action.
worst = 0.0
for key, fc in src_curves.items():
    for f in range(1, 25):
        worst = max(worst, abs(fc.evaluate(f) - fcurves[key].evaluate(f)))
result["prompt_max_change"] = worst
# Quaternion keys stay in one hemisphere from one frame to the next.
flips = 0
for bone in mapping.bones.values():
    pb = obj.pose.bones[bone]
    if pb.rotation_mode == "QUATERNION":
        q = np.array(
            [
                [
                    fcurves[(addon.rig_io.bone_path(bone, "rotation_quaternion"), i)].evaluate(f)
                    for i in range(4)
                ]
                for f in range(24, 25 + frames)
            ]
        )
        flips += int((np.sum(q[1:] * q[:-1], axis=1) < 0).sum())
result["quaternion_flips"] = flips

# Undo restores the previous state.
bpy.ops.ed.undo()
obj = bpy.data.objects[obj_name]
result["after_undo_action"] = (
    obj.animation_data.action.name if obj.animation_data and obj.animation_data.action else None
)
result["after_undo_actions"] = sorted(a.name for a in bpy.data.actions)
result["after_undo_source_unchanged"] = (
    common.action_snapshot(addon, bpy.data.actions[source_name], obj) == before
)
common.finish(args, result)
