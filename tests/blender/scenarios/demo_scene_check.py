"""Scenario: builds the demo's scene with scripts/blender/demo_scene.py (a take as the prompt
when args["take"] is given, else the rest pose) and reports what it keyed: the prompt read back
through the add-on's rig_io against the take read natively, and the arm gesture's keys."""

import contextlib
import io

import bpy
import common
import demo_scene
import numpy as np

args = common.arguments()
argv = ["--out", args["out"], "--prompt-end", "60", "--gesture-end", "120"]
if args.get("take"):
    argv += ["--take", args["take"], "--take-start", str(args.get("take_start", 4.0))]
log = io.StringIO()
with contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
    code = demo_scene.main(argv)
result = {"code": code, "log": log.getvalue()}
if code == 0:
    bpy.ops.wm.open_mainfile(filepath=args["out"])
    addon = demo_scene.addon_package()
    dn = addon.native_loader.native()
    obj = bpy.data.objects["SMPL"]
    action = obj.animation_data.action
    mapping = addon.mapping_store.mapping_for_object(obj)
    rig = addon.rig_io.RigIO(obj, mapping)
    prompt = rig.read_clip(action, range(1, 61), 30.0)
    names = list(dn.smpl_joint_names())
    keyed = rig.keyed_bones(action)
    result.update(
        scene_range=[bpy.context.scene.frame_start, bpy.context.scene.frame_end],
        keyed_bones=sorted(keyed),
        last_key={b: keyed[b] for b in keyed},
    )
    rotations = np.asarray(prompt.rotations)
    # How much each joint moves over the prompt (the largest angle from its first frame).
    result["prompt_motion_deg"] = {
        n: float(
            np.max(
                common.angle_between(
                    np.repeat(np.asarray(dn.axis_angle_to_matrix(rotations[0, j]))[None], 60, 0),
                    np.array([dn.axis_angle_to_matrix(r) for r in rotations[:, j]]),
                )
            )
        )
        for j, n in enumerate(names)
    }
    if args.get("take"):
        take = dn.read_bvh(args["take"]).resample(30.0)
        first = int(round(args.get("take_start", 4.0) * 30))
        take = take.slice(first, first + 60)
        joints = [n for n in names if n != "pelvis"]
        result["max_joint_error_deg"] = {
            n: float(np.max(v)) for n, v in common.smpl_local_angles(prompt, take, joints).items()
        }
        result["root_height_error"] = float(
            np.max(np.abs(np.asarray(prompt.trans)[:, 1] - np.asarray(take.trans)[:, 1]))
        )
        start = np.asarray(prompt.trans)[0]
        result["root_start_horizontal"] = [float(start[0]), float(start[2])]
        root = [np.asarray(dn.axis_angle_to_matrix(r)) for r in np.asarray(prompt.rotations)[:, 0]]
        forward = np.sum([m[:, 2] for m in root], axis=0)
        result["mean_heading_deg"] = float(np.degrees(np.arctan2(forward[0], forward[2])))
    # The arm gesture: the angle each arm bone turns between consecutive whole frames over
    # the first gesture keys (a flipped quaternion hemisphere makes a jump of ~360 degrees
    # in the interpolation, seen as a large turn in one frame).
    frames = list(range(55, 101))
    after = rig.read_clip(action, frames, 30.0)
    rot = np.asarray(after.rotations)
    result["arm_max_step_deg"] = {}
    for n in ("left_shoulder", "right_shoulder", "left_elbow", "right_elbow"):
        j = names.index(n)
        m = np.array([dn.axis_angle_to_matrix(r) for r in rot[:, j]])
        result["arm_max_step_deg"][n] = float(np.max(common.angle_between(m[:-1], m[1:])))
common.finish(args, result)
