"""Shared by the scenario scripts that tests/blender runs inside Blender (the `blender`
executable, or Python with the bpy module). A scenario gets one JSON argument (after '--'
under Blender) and writes its findings as JSON to the path in its "result" key; the pytest
side asserts on them."""
from __future__ import annotations

import json
import math
import sys

import numpy as np

import bpy


def arguments() -> dict:
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    return json.loads(argv[0])


def finish(args: dict, result: dict) -> None:
    with open(args["result"], "w", encoding="utf-8") as f:
        json.dump(result, f, indent=1, default=float)
    sys.modules.pop("__mp_main__", None)


def install_addon(zip_path: str):
    """Installs the zip as a user add-on and enables it; returns the add-on's package."""
    import importlib

    bpy.ops.preferences.addon_install(filepath=zip_path, overwrite=True)
    bpy.ops.preferences.addon_enable(module="dancelm")
    return importlib.import_module("dancelm")


def key_rotation(pb, frame: int, matrix) -> None:
    """Keys a pose bone's rotation (any mode) to a 3x3 rotation matrix."""
    from mathutils import Matrix

    m = Matrix([list(r) for r in matrix])
    if pb.rotation_mode == "QUATERNION":
        pb.rotation_quaternion = m.to_quaternion()
        pb.keyframe_insert("rotation_quaternion", frame=frame)
    elif pb.rotation_mode == "AXIS_ANGLE":
        axis, angle = m.to_quaternion().to_axis_angle()
        pb.rotation_axis_angle = (angle, *axis)
        pb.keyframe_insert("rotation_axis_angle", frame=frame)
    else:
        pb.rotation_euler = m.to_euler(pb.rotation_mode)
        pb.keyframe_insert("rotation_euler", frame=frame)


def rot(axis, angle):
    from mathutils import Matrix

    return [list(r) for r in Matrix.Rotation(angle, 3, axis)]


# Bones put in other rotation modes, so reading and writing cover every mode.
ROTATION_MODES = {"left_elbow": "XYZ", "right_elbow": "ZXY", "right_shoulder": "AXIS_ANGLE",
                  "spine3": "YZX", "left_knee": "ZYX"}
CONTROLLED = ("left_shoulder", "left_elbow")


def build_scene(addon, fps: int = 30, prompt_end: int = 24, control_end: int = 72, name: str = "Armature"):
    """An SMPL-named rig with a keyed prompt (frames 1..prompt_end: hips sway, spine and
    right arm move, knees bend) and a left-arm gesture keyed over 1..control_end."""
    scene = bpy.context.scene
    for o in [o for o in scene.objects if o.type in {"MESH", "LIGHT", "CAMERA"}]:
        bpy.data.objects.remove(o)  # the start-up file's cube, light and camera
    bpy.context.view_layer.update()
    scene.render.fps, scene.render.fps_base = fps, 1.0
    scene.frame_start, scene.frame_end = 1, prompt_end
    obj = addon.smpl_rig.create_smpl_armature(name)
    for bone, mode in ROTATION_MODES.items():
        obj.pose.bones[bone].rotation_mode = mode
    pose = obj.pose.bones
    for f in range(1, prompt_end + 1, 4):
        s = math.sin(f / 6.0)
        pose["pelvis"].location = (0.05 * s, 0.0, 0.02 * s)
        pose["pelvis"].keyframe_insert("location", frame=f)
        key_rotation(pose["pelvis"], f, rot("Z", 0.2 * s))
        key_rotation(pose["spine3"], f, rot("X", 0.15 * s))
        key_rotation(pose["right_shoulder"], f, rot("Y", -0.5 - 0.3 * s))
        key_rotation(pose["right_elbow"], f, rot("Z", -0.4 * s))
        key_rotation(pose["left_knee"], f, rot("X", 0.3 + 0.2 * s))
    for f in range(1, control_end + 1, 6):
        a = 0.9 * math.sin(f / 9.0)
        key_rotation(pose["left_shoulder"], f, rot("Y", 0.6 * a))
        key_rotation(pose["left_elbow"], f, rot("Z", 0.3 + 0.5 * a))
    return scene, obj


def action_snapshot(addon, action, obj) -> list:
    """Every F-curve of an action with all keyframe data, for exact comparison."""
    out = []
    for fc in addon.action_compat.action_fcurves(action, obj):
        n = len(fc.keyframe_points)
        data = {}
        for attr in ("co", "handle_left", "handle_right"):
            a = np.empty(2 * n)
            fc.keyframe_points.foreach_get(attr, a)
            data[attr] = a.tolist()
        data["interpolation"] = [k.interpolation for k in fc.keyframe_points]
        data["handle_types"] = [(k.handle_left_type, k.handle_right_type) for k in fc.keyframe_points]
        out.append([fc.data_path, fc.array_index, fc.group.name if fc.group else "", data])
    return sorted(out, key=lambda e: (e[0], e[1]))


def local_matrices(addon, obj, action, bone: str, frames) -> np.ndarray:
    """(T,3,3) local rotation of a bone evaluated through an action at frames."""
    rig_map = addon.rig_map
    rig = addon.rig_io.RigIO(obj, rig_map.detect([b.name for b in obj.data.bones]))
    _, local = rig.read_motion(action, frames)
    return local[:, rig.names.index(bone)]


def angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Geodesic angles (degrees) between stacks of rotation matrices."""
    r = np.einsum("tji,tjk->tik", a, b)
    c = np.clip((np.trace(r, axis1=1, axis2=2) - 1) / 2, -1.0, 1.0)
    return np.degrees(np.arccos(c))
