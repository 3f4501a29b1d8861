"""Shared by the scenario scripts that tests/blender runs inside Blender (the `blender`
executable, or Python with the bpy module). A scenario gets one JSON argument (after '--'
under Blender) and writes its findings as JSON to the path in its "result" key; the pytest
side asserts on them."""

from __future__ import annotations

import json
import math
import sys

import bpy
import numpy as np

# The Blender helpers that scenarios share with the Blender scripts live in scripts/blender,
# which the Blender loader that runs every scenario puts on sys.path (tests/blender/
# conftest.py): panel_layout (drawing a panel into a recording layout) and retarget_rigs
# (the rig builders).
from panel_layout import Recorder, button, draw_panel  # noqa: F401


def arguments() -> dict:
    argv = sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else sys.argv[1:]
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


def install_with_model(args: dict):
    """install_addon(args["zip"]) with the preferences set to args["model"] on one thread;
    returns (the add-on's package, its native module, its preferences)."""
    addon = install_addon(args["zip"])
    prefs = bpy.context.preferences.addons["dancelm"].preferences
    prefs.model_path = args["model"]
    prefs.threads = 1
    return addon, addon.native_loader.native(), prefs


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
ROTATION_MODES = {
    "left_elbow": "XYZ",
    "right_elbow": "ZXY",
    "right_shoulder": "AXIS_ANGLE",
    "spine3": "YZX",
    "left_knee": "ZYX",
}
CONTROLLED = ("left_shoulder", "left_elbow")


def build_scene(
    addon, fps: int = 30, prompt_end: int = 24, control_end: int = 72, name: str = "Armature"
):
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
        data["handle_types"] = [
            (k.handle_left_type, k.handle_right_type) for k in fc.keyframe_points
        ]
        out.append([fc.data_path, fc.array_index, fc.group.name if fc.group else "", data])
    return sorted(out, key=lambda e: (e[0], e[1]))


def local_matrices(addon, obj, action, bone: str, frames) -> np.ndarray:
    """(T,3,3) local rotation of a bone evaluated through an action at frames."""
    rig = addon.rig_io.RigIO(obj, addon.mapping.detect([b.name for b in obj.data.bones]))
    _, local = rig.read_motion(action, frames)
    return local[:, rig.names.index(bone)]


def angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Geodesic angles (degrees) between stacks of rotation matrices."""
    r = np.einsum("tji,tjk->tik", a, b)
    c = np.clip((np.trace(r, axis1=1, axis2=2) - 1) / 2, -1.0, 1.0)
    return np.degrees(np.arccos(c))


def custom_properties(obj) -> str:
    """Every custom property of the object and its pose bones, as one comparable string."""

    def plain(v):
        return (
            v.to_list() if hasattr(v, "to_list") else (v.to_dict() if hasattr(v, "to_dict") else v)
        )

    out = {f"object[{k}]": plain(obj[k]) for k in obj.keys()}
    for pb in obj.pose.bones:
        for k in pb.keys():
            out[f"{pb.name}[{k}]"] = plain(pb[k])
    return json.dumps(out, sort_keys=True, default=str)


def evaluated_clip(addon, obj, mapping, frames, fps: float, posed=None):
    """The motion Blender evaluates (constraints included) at scene `frames`, read back into
    an SMPL-space Clip through the native Retarget of `mapping` on `obj`: what renders,
    independent of the F-curves the add-on wrote. `posed`: another armature object with the
    same bones at the same rest whose evaluated pose is read instead (a generated Rigify
    rig read on its DEF- skeleton, `obj`). Returns (clip, RigIO)."""
    rio = addon.rig_io.RigIO(obj, mapping)
    posed = posed or obj
    scene = bpy.context.scene
    rest = rio.rest_orientations
    T, J = len(frames), len(rio.names)
    local = np.empty((T, J, 3, 3))
    positions = np.empty((T, 3))
    for t, f in enumerate(frames):
        scene.frame_set(int(f))
        ev = posed.evaluated_get(bpy.context.evaluated_depsgraph_get())
        world = np.array([np.array(ev.pose.bones[n].matrix)[:3, :3] for n in rio.names])
        u, _, vt = np.linalg.svd(world)  # pose matrices may carry scale: keep their rotation
        world = u @ vt
        for j, p in enumerate(rio.parents):
            if p < 0:
                local[t, j] = rest[j].T @ world[j]
            else:
                local[t, j] = (rest[p].T @ rest[j]).T @ world[p].T @ world[j]
        positions[t] = tuple(ev.pose.bones[rio.names[0]].head)
    return rio.retarget.to_smpl(fps, positions, local), rio


def smpl_local_angles(a, b, joints) -> dict:
    """Per SMPL joint name: geodesic angles (degrees, per frame) between the local rotations
    of two Clips."""
    import dancelm_native as dn

    names = list(dn.smpl_joint_names())
    ra, rb = np.asarray(a.rotations), np.asarray(b.rotations)
    out = {}
    for joint in joints:
        j = names.index(joint)
        ma = np.array([dn.axis_angle_to_matrix(v) for v in ra[:, j]])
        mb = np.array([dn.axis_angle_to_matrix(v) for v in rb[:, j]])
        out[joint] = angle_between(ma, mb)
    return out


def quantization_bound_deg(addon, model_path: str, joint: str) -> float:
    """Half a bin on each axis-angle channel of `joint`, as an angle (the tokenizer's error)."""
    tok = addon.models.load(model_path).tokenizer
    spec = json.loads(tok.spec_json())
    half = {c["name"]: (c["hi"] - c["lo"]) / spec["bins"] / 2 for c in spec["channels"]}
    return math.degrees(math.sqrt(sum(half[f"{joint}.{x}"] ** 2 for x in "xyz")))


def unkeyed_channels(addon, obj, action, bones, location_bones, frames) -> list:
    """'bone.attribute[i]' for each rotation channel of `bones` (in the bone's mode) and
    location channel of `location_bones` that lacks a key on some frame of `frames`."""
    fcurves = {
        (fc.data_path, fc.array_index): fc for fc in addon.action_compat.action_fcurves(action, obj)
    }
    missing = []
    want = set(int(f) for f in frames)
    for bone in bones:
        attr, count = addon.rig_io.rotation_path(obj.pose.bones[bone])
        channels = [(attr, i) for i in range(count)] + (
            [("location", i) for i in range(3)] if bone in location_bones else []
        )
        for attr, i in channels:
            fc = fcurves.get((addon.rig_io.bone_path(bone, attr), i))
            keyed = set()
            if fc is not None:
                co = np.empty(2 * len(fc.keyframe_points))
                fc.keyframe_points.foreach_get("co", co)
                keyed = set(np.round(co[0::2]).astype(int).tolist())
            if not want <= keyed:
                missing.append(f"{bone}.{attr}[{i}]")
    return missing


PRIMARY_CHILD = {"pelvis": "spine1", "spine3": "neck"}


def smpl_world(clip) -> np.ndarray:
    """(T,24,3,3) world rotations of a Clip (SMPL forward kinematics)."""
    import dancelm_native as dn

    parents = list(dn.smpl_parents())
    rot = np.asarray(clip.rotations)
    local = np.array([[dn.axis_angle_to_matrix(v) for v in frame] for frame in rot])
    world = np.empty_like(local)
    for j, p in enumerate(parents):
        world[:, j] = local[:, j] if p < 0 else world[:, p] @ local[:, j]
    return world


def smpl_ancestors(joint: str) -> list:
    import dancelm_native as dn

    names, parents = list(dn.smpl_joint_names()), list(dn.smpl_parents())
    out, p = [], parents[names.index(joint)]
    while p >= 0:
        out.append(names[p])
        p = parents[p]
    return out


def primary_child(joint: str) -> str:
    import dancelm_native as dn

    names, parents = list(dn.smpl_joint_names()), list(dn.smpl_parents())
    kids = [names[k] for k, p in enumerate(parents) if p == names.index(joint)]
    return PRIMARY_CHILD.get(joint, kids[0] if kids else "")


def kept_relative(clip, joint: str, kept, skip=()) -> tuple:
    """(T,3,3) rotation of SMPL `joint` relative to its nearest ancestor among `kept` and
    not in `skip` (the tokenizer's joints: a joint it drops folds into the joint below, so
    that is what a controlled joint holds), and (T,3) the direction of its bone in that
    frame."""
    import dancelm_native as dn

    names, parents = list(dn.smpl_joint_names()), list(dn.smpl_parents())
    offsets = np.asarray(dn.smpl_offsets())
    world = smpl_world(clip)
    j = names.index(joint)
    a = parents[j]
    while a >= 0 and (names[a] not in kept or names[a] in skip):
        a = parents[a]
    rel = world[:, j] if a < 0 else np.einsum("tba,tbc->tac", world[:, a], world[:, j])
    kids = [k for k, p in enumerate(parents) if p == j]
    k = names.index(PRIMARY_CHILD[joint]) if joint in PRIMARY_CHILD else kids[0]
    d = rel @ offsets[k]
    return rel, d / np.linalg.norm(d, axis=1, keepdims=True)


def bone_direction_cosines(a, b, joints) -> dict:
    """Per SMPL joint: mean cosine between the world directions of its bone (towards its
    primary child) in two Clips."""
    import dancelm_native as dn

    names, parents = list(dn.smpl_joint_names()), list(dn.smpl_parents())
    offsets = np.asarray(dn.smpl_offsets())
    wa, wb = smpl_world(a), smpl_world(b)
    out = {}
    for joint in joints:
        j = names.index(joint)
        kids = [k for k, p in enumerate(parents) if p == j]
        if not kids:
            continue
        k = names.index(PRIMARY_CHILD[joint]) if joint in PRIMARY_CHILD else kids[0]
        da, db = wa[:, j] @ offsets[k], wb[:, j] @ offsets[k]
        cos = np.sum(da * db, axis=1) / np.linalg.norm(da, axis=1) / np.linalg.norm(db, axis=1)
        out[joint] = float(cos.mean())
    return out
