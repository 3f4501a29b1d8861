"""Scenario: builds every rig kind (retarget_rigs.py), auto-detects its mapping, writes one
SMPL-space dance onto it through the add-on's RigIO, lets Blender evaluate the rig (with
its constraints: on a generated Rigify rig the DEF- bones follow the FK controls), and
reports per rig and per mapped bone the mean and lowest cosine between the bone's world
direction and the SMPL motion's FK direction (axis-converted), the read-back error of
the written keys, the detection report and the root scale; plus an in-place write."""

import math
import random

import blender_addon
import bpy
import common
import numpy as np
import retarget_rigs as rigs

args = common.arguments()
addon = blender_addon.checkout_addon()
addon.register()
dn = addon.native_loader.native()
store, rig_io = addon.mapping_store, addon.rig_io
NAMES, PARENTS = dn.smpl_joint_names(), dn.smpl_parents()
OFFSETS = np.asarray(dn.smpl_offsets())
C = np.asarray(dn.blender_to_smpl_axes())
PRIMARY = {"pelvis": "spine1", "spine3": "neck"}
LEAF = {
    "head": (0, 1, 0),
    "left_foot": (0, 0, 1),
    "right_foot": (0, 0, 1),
    "left_hand": (1, 0, 0),
    "right_hand": (-1, 0, 0),
}
result = {"blender": bpy.app.version_string, "rigs": {}}

scene = bpy.context.scene
for o in list(scene.objects):
    bpy.data.objects.remove(o)
scene.render.fps, scene.render.fps_base = 30, 1.0


def dance(frames: int, seed: int):
    """A smooth SMPL-space dance: every joint swings on its own sines, the pelvis turns
    half a turn and travels, the body bobs."""
    rng = np.random.default_rng(seed)
    t = np.arange(frames) / 30.0
    amp = np.full(24, 0.35)
    for j, n in enumerate(NAMES):
        if any(k in n for k in ("shoulder", "hip", "elbow", "knee")):
            amp[j] = 0.7
    rot = np.zeros((frames, 24, 3))
    for j in range(24):
        for a in range(3):
            w, ph = rng.uniform(1.0, 4.0), rng.uniform(0, 2 * math.pi)
            rot[:, j, a] = amp[j] * np.sin(w * t + ph) * rng.uniform(0.4, 1.0)
    yaw = np.linspace(0, math.pi, frames)
    for k in range(frames):  # heading about SMPL's up axis composed with the sway
        sway = dn.axis_angle_to_matrix(rot[k, 0])
        turn = dn.axis_angle_to_matrix(np.array([0.0, yaw[k], 0.0]))
        rot[k, 0] = dn.matrix_to_axis_angle(np.asarray(turn) @ np.asarray(sway))
    trans = np.stack([0.8 * np.sin(t), 0.93 + 0.05 * np.sin(5 * t), 0.6 * t], axis=1)
    return dn.Clip(30.0, trans, rot)


def rodrigues(v):
    """(N,3) axis-angle vectors -> (N,3,3)."""
    angle = np.linalg.norm(v, axis=1)
    axis = v / np.where(angle > 1e-12, angle, 1.0)[:, None]
    k = np.zeros((len(v), 3, 3))
    k[:, 0, 1], k[:, 0, 2], k[:, 1, 2] = -axis[:, 2], axis[:, 1], -axis[:, 0]
    k -= np.transpose(k, (0, 2, 1))
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + s * k + (1 - c) * (k @ k)


def smpl_fk(clip):
    """World rotations (T,24,3,3) and joint positions (T,24,3) of a Clip (SMPL axes)."""
    rot = np.asarray(clip.rotations)
    T = rot.shape[0]
    local = rodrigues(rot.reshape(-1, 3)).reshape(T, 24, 3, 3)
    world = np.zeros_like(local)
    pos = np.zeros((T, 24, 3))
    trans = np.asarray(clip.trans)
    for j, p in enumerate(PARENTS):
        if p < 0:
            world[:, j] = local[:, j]
            pos[:, j] = trans
        else:
            world[:, j] = world[:, p] @ local[:, j]
            pos[:, j] = pos[:, p] + np.einsum("tab,b->ta", world[:, p], OFFSETS[j])
    return world, pos


def judged_target(j, judge):
    """The SMPL joint whose judged bone ends SMPL joint j's bone: its primary child, or the
    first mapped joint below it along primary children; None: judge j's own bone axis."""
    n = NAMES[j]
    kids = [k for k, p in enumerate(PARENTS) if p == j]
    while kids:
        k = NAMES.index(PRIMARY[NAMES[j]]) if NAMES[j] in PRIMARY and len(kids) > 1 else kids[0]
        if NAMES[k] in judge:
            return k
        j = k
        kids = [c for c, p in enumerate(PARENTS) if p == j]
    del n
    return None


def leaf_direction(j):
    n = NAMES[j]
    if n in LEAF:
        return np.array(LEAF[n], dtype=float)
    kids = [k for k, p in enumerate(PARENTS) if p == j]
    k = NAMES.index(PRIMARY[n]) if n in PRIMARY else kids[0]
    return OFFSETS[k] / np.linalg.norm(OFFSETS[k])


def measure(obj, clip, frames, judge, folded=()):
    """Per judged SMPL joint: (mean, min) cosine between the rig bone's world direction and
    SMPL's, over `frames` (scene frames, clip frame = scene frame - 1)."""
    world, pos = smpl_fk(clip)
    cos = {NAMES.index(n): [] for n in judge}
    for f in frames:
        scene.frame_set(f)
        ev = obj.evaluated_get(bpy.context.evaluated_depsgraph_get())
        mw = np.array(ev.matrix_world)
        rot_w = mw[:3, :3] / np.linalg.norm(mw[:3, :3], axis=0)
        t = f - 1
        heads = {
            n: mw[:3, :3] @ np.array(ev.pose.bones[b].head) + mw[:3, 3] for n, b in judge.items()
        }
        for j in cos:
            k = judged_target(j, judge)
            if k is not None:
                rig_dir = C @ (heads[NAMES[k]] - heads[NAMES[j]])
                smpl_dir = pos[t, k] - pos[t, j]
            else:
                m = np.array(ev.pose.bones[judge[NAMES[j]]].matrix)[:3, :3]
                rig_dir = C @ (rot_w @ m[:, 1])
                smpl_dir = world[t, j] @ leaf_direction(j)
            cos[j].append(
                float(
                    np.dot(rig_dir, smpl_dir) / np.linalg.norm(rig_dir) / np.linalg.norm(smpl_dir)
                )
            )
    return {NAMES[j]: {"mean": float(np.mean(v)), "min": float(np.min(v))} for j, v in cos.items()}


def world_rotations(clip):
    return smpl_fk(clip)[0]


def read_back_error(rio, action, clip, frames, skip=()):
    back = rio.read_clip(action, frames, 30.0)
    a, b = world_rotations(clip), world_rotations(back)
    mapped = [NAMES.index(n) for n in rio.mapping.bones if n not in skip]
    r = np.einsum("tjba,tjbc->tjac", a[:, mapped], b[:, mapped])
    ang = np.degrees(np.arccos(np.clip((np.trace(r, axis1=2, axis2=3) - 1) / 2, -1, 1)))
    trans = float(np.abs(np.asarray(back.trans) - np.asarray(clip.trans)).max())
    return float(ang.max()), trans


def run_rig(label, obj, judge_preset=None, clip=None, frames=None, in_place_check=False):
    names = [b.name for b in obj.data.bones]
    mapping = store.mapping_for_object(obj)
    rio = rig_io.RigIO(obj, mapping)
    entry = {
        "preset": mapping.preset,
        "count": mapping.count,
        "missing": mapping.missing,
        "alternatives": mapping.alternatives,
        "notes": mapping.notes,
        "summary": mapping.summary(),
        "chains": mapping.chains,
        "map": dict(mapping.bones),
        "method": mapping.method,
        "confidence": dict(mapping.confidence),
        "root_scale": float(rio.retarget.root_scale),
        "folded": list(rio.retarget.folded_smpl_joints()),
        "bones": len(names),
    }
    entry["settings_changed"] = store.apply_rig_settings(obj, mapping)
    action = bpy.data.actions.new(f"{label}.dance")
    addon.action_compat.assign_action(obj, action)
    scene_frames = list(range(1, clip.frames + 1))
    rio.write_clip(action, clip, scene_frames, 0)
    addon.action_compat.assign_action(obj, action)  # again: 4.4+ assigns the slot made by writing
    if judge_preset:
        judge_map = addon.mapping.resolve(names, addon.mapping.PRESETS[judge_preset])
        judge = {
            j: b for j, b in judge_map.bones.items() if j in mapping.bones
        }  # what the mapping moves
    else:
        judge = {j: mapping.positions.get(j, b) for j, b in mapping.bones.items()}
    entry["judged_on"] = judge_preset or mapping.preset
    entry["judged_bones"] = judge
    entry["cosine"] = measure(obj, clip, frames, judge, entry["folded"])
    if label == "mixamo_apose_fbx":  # the measure can fail: the same keys against another dance
        other = measure(obj, dance(60, 2), frames[:5], judge)
        entry["control_other_dance_worst_mean"] = min(v["mean"] for v in other.values())
    entry["readback_max_deg"], entry["readback_trans_max_m"] = read_back_error(
        rio, action, clip, scene_frames, skip=entry["folded"]
    )
    if (
        label == "rigify_generated"
    ):  # root motion: on the torso control, and the DEF- pelvis follows it
        entry["root_motion_bone"] = rio.root_motion_bone
        entry["location_keyed_bones"] = sorted(
            {
                fc.data_path.split('"')[1]
                for fc in addon.action_compat.action_fcurves(action, obj)
                if fc.data_path.endswith(".location")
            }
        )
        err = []
        for f in frames:
            scene.frame_set(f)
            ev = obj.evaluated_get(bpy.context.evaluated_depsgraph_get())
            head = np.array(ev.pose.bones["DEF-spine"].head)  # armature space, as the Clip's place
            smpl = (rio.unit_scale / rio.retarget.root_scale) * (rio.axis_conversion @ head)
            err.append(float(np.abs(smpl - np.asarray(clip.trans)[f - 1]).max()))
        entry["def_pelvis_trans_max_err_m"] = max(err)
        entry["trans_range_m"] = float(np.ptp(np.asarray(clip.trans), axis=0).max())
    if in_place_check:
        mapping.in_place = True
        still = rig_io.RigIO(obj, mapping)
        act2 = bpy.data.actions.new(f"{label}.in_place")
        addon.action_compat.assign_action(obj, act2)
        still.write_clip(act2, clip, scene_frames, 0)
        addon.action_compat.assign_action(obj, act2)
        pelvis = judge["pelvis"]
        xy = []
        for f in frames:
            scene.frame_set(f)
            ev = obj.evaluated_get(bpy.context.evaluated_depsgraph_get())
            xy.append(list(ev.matrix_world @ ev.pose.bones[pelvis].head))
        xy = np.array(xy)
        entry["in_place_horizontal_range_m"] = float(np.ptp(xy[:, :2], axis=0).max())
        entry["in_place_vertical_range_m"] = float(np.ptp(xy[:, 2]))
        addon.action_compat.assign_action(obj, action)
        mapping.in_place = False
    obj.hide_set(True) if hasattr(obj, "hide_set") else None
    result["rigs"][label] = entry


clip = dance(60, 1)
frames = list(range(1, 61, 3))
rng = random.Random(5)
todo = args.get("rigs") or [
    "smpl_tpose",
    "mixamo_apose_fbx",
    "mixamo_plain_rotated",
    "daz_apose",
    "cmu_mb",
    "mixamo_missing",
    "metarig",
    "rigify_generated",
    "rigify_def",
    "unreal_fbx",
    "vroid_apose",
    "vroid_no_collars",
    "auto_rig_pro",
]
for label in todo:
    if label == "smpl_tpose":
        obj = rigs.humanoid(addon, label, rigs.MESHCAPADE, rng)
        run_rig(label, obj, clip=clip, frames=frames)
    elif label == "mixamo_apose_fbx":
        obj = rigs.mixamo(addon, label, rng, arm_down_deg=45, leg_scale=1.15, fbx_like=True)
        run_rig(label, obj, clip=clip, frames=frames, in_place_check=True)
    elif label == "mixamo_plain_rotated":
        from mathutils import Matrix

        mw = (
            Matrix.Translation((1.0, 2.0, 0.0))
            @ Matrix.Rotation(math.radians(70), 4, "Z")
            @ Matrix.Scale(1.3, 4)
        )
        obj = rigs.mixamo(addon, label, rng, prefix="", matrix_world=mw)
        run_rig(label, obj, clip=clip, frames=frames)
    elif label == "daz_apose":
        obj = rigs.daz(addon, label, rng, arm_down_deg=40)
        run_rig(label, obj, clip=clip, frames=frames)
    elif label == "cmu_mb":
        obj = rigs.cmu_mb(addon, label, rng, leg_scale=0.9)
        run_rig(label, obj, clip=clip, frames=frames)
    elif label == "mixamo_missing":
        obj = rigs.mixamo(
            addon,
            label,
            rng,
            arm_down_deg=30,
            skip=("spine2", "left_collar", "right_hand", "left_foot"),
        )
        run_rig(label, obj, clip=clip, frames=frames)
    elif label in ("metarig", "rigify_generated", "rigify_def"):
        if "meta" not in globals():  # generated before the metarig is posed or animated
            rigs.enable_rigify()
            meta = rigs.metarig("metarig")
            generated = rigs.generate_rigify(meta)
        if label == "metarig":
            run_rig(label, meta, clip=clip, frames=frames)
        else:
            if label == "rigify_generated":
                run_rig(label, generated, judge_preset="Rigify DEF", clip=clip, frames=frames)
            else:
                game = rigs.def_skeleton(generated, meta)
                run_rig(label, game, clip=clip, frames=frames)
    elif label == "unreal_fbx":
        run_rig(label, rigs.unreal(addon, label, rng), clip=clip, frames=frames)
    elif label == "vroid_apose":
        run_rig(label, rigs.vroid(addon, label, rng, arm_down_deg=35), clip=clip, frames=frames)
    elif label == "vroid_no_collars":
        obj = rigs.vroid(addon, label, rng, skip=("left_collar", "right_collar"))
        run_rig(label, obj, clip=clip, frames=frames)
    elif label == "auto_rig_pro":
        run_rig(
            label, rigs.auto_rig_pro(addon, label, rng, leg_scale=1.1), clip=clip, frames=frames
        )
common.finish(args, result)
