"""Builds the rig kinds the retargeting tests (and render_retarget_example.py) use, from scratch
in headless Blender: SMPL-proportioned rigs under other naming conventions (Mixamo with and
without the namespace, Daz Genesis with bend/twist bones, CMU MotionBuilder names), in T- or
A-pose, with random bone rolls, longer legs, and an FBX-like armature object (Y-up bones in
centimetres, rotated 90 degrees and scaled 0.01); Rigify's human metarig, a rig generated from
it, and the DEF- deform skeleton of that rig as a game-engine export holds it."""

from __future__ import annotations

import math
import random

import bpy
import numpy as np
from mathutils import Matrix, Vector


def smpl_joints(addon, leg_scale: float = 1.0, arm_down_deg: float = 0.0) -> dict:
    """SMPL joint -> rest position (Blender axes, metres), feet on the ground, with the legs
    stretched by `leg_scale` and the arms lowered by `arm_down_deg` (an A-pose)."""
    pos = {
        k: np.array(v, dtype=float) for k, v in addon.smpl_rig.smpl_rest_positions_blender().items()
    }
    for side in ("left", "right"):
        hip = pos[f"{side}_hip"].copy()
        for j in (f"{side}_knee", f"{side}_ankle", f"{side}_foot"):
            d = pos[j] - hip
            pos[j] = hip + np.array([d[0], d[1], d[2] * leg_scale])
        sign = 1.0 if side == "left" else -1.0
        shoulder = pos[f"{side}_shoulder"].copy()
        rot = np.array(Matrix.Rotation(sign * math.radians(arm_down_deg), 3, "Y"))
        for j in (f"{side}_elbow", f"{side}_wrist", f"{side}_hand"):
            pos[j] = shoulder + rot @ (pos[j] - shoulder)
    low = min(p[2] for p in pos.values())
    for p in pos.values():
        p[2] -= low - 0.02
    return pos


def lerp(a, b, t):
    return a + (b - a) * t


def build(name: str, bones: list, rng: random.Random, fbx_like: bool = False, matrix_world=None):
    """An armature object from (name, parent, head, tail) in world metres; random rolls.
    `fbx_like`: bone data authored Y-up in centimetres under an object rotated 90 degrees
    about X and scaled 0.01, as Mixamo FBX imports are."""
    arm = bpy.data.armatures.new(name)
    obj = bpy.data.objects.new(name, arm)
    bpy.context.scene.collection.objects.link(obj)
    if fbx_like:
        obj.matrix_world = Matrix.Rotation(math.pi / 2, 4, "X") @ Matrix.Scale(0.01, 4)
    elif matrix_world is not None:
        obj.matrix_world = matrix_world
    bpy.context.view_layer.update()
    inverse = obj.matrix_world.inverted()
    for other in bpy.context.selected_objects:
        other.select_set(False)
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    bpy.ops.object.mode_set(mode="EDIT")
    edit = {}
    for bone_name, parent, head, tail in bones:
        b = arm.edit_bones.new(bone_name)
        b.head = inverse @ Vector(tuple(head))
        b.tail = inverse @ Vector(tuple(tail))
        b.roll = rng.uniform(-math.pi, math.pi)
        if parent:
            b.parent = edit[parent]
        edit[bone_name] = b
    bpy.ops.object.mode_set(mode="OBJECT")
    for pb in obj.pose.bones:
        pb.rotation_mode = "QUATERNION"
    return obj


def _leaf_tail(joint, pos):
    up, forward = np.array([0, 0, 1.0]), np.array([0, -1.0, 0])
    if joint == "head":
        return pos["head"] + 0.2 * up
    if joint.endswith("_foot"):
        return pos[joint] + 0.06 * forward
    if joint.endswith("_hand"):
        side = joint.split("_")[0]
        d = pos[joint] - pos[f"{side}_wrist"]
        return pos[joint] + 0.08 * d / np.linalg.norm(d)
    raise KeyError(joint)


def humanoid(
    addon,
    name: str,
    names: dict,
    rng,
    *,
    extras=(),
    skip=(),
    leg_scale=1.0,
    arm_down_deg=0.0,
    fbx_like=False,
    matrix_world=None,
):
    """An SMPL-shaped rig whose bone for SMPL joint j is names[j]. `extras`: (bone, parent
    joint-or-bone, child joint, fraction) inserts a bone part-way from the parent's joint to
    the child joint, which then hangs from it (chains, twist and in-between bones); `skip`:
    SMPL joints left out (their children hang from the joint above)."""
    dn = addon.native_loader.native()
    smpl_names, parents = dn.smpl_joint_names(), dn.smpl_parents()
    pos = smpl_joints(addon, leg_scale, arm_down_deg)
    primary = {"pelvis": "spine1", "spine3": "neck"}
    parent_of = {}
    for j, n in enumerate(smpl_names):
        p = parents[j]
        while p >= 0 and smpl_names[p] in skip:
            p = parents[p]
        parent_of[n] = smpl_names[p] if p >= 0 else None
    children = {}
    for n, p in parent_of.items():
        if n not in skip and p is not None:
            children.setdefault(p, []).append(n)
    inserted = {}  # child joint -> (bone, head) inserted above it
    for bone, parent_joint, child, frac in extras:
        inserted[child] = (bone, lerp(pos[parent_joint], pos[child], frac), parent_joint)
    bones = []
    for j, n in enumerate(smpl_names):
        if n in skip:
            continue
        head = pos[n]
        kids = children.get(n, [])
        target = primary.get(n) if primary.get(n) in kids else (kids[0] if kids else None)
        if target is not None and target in inserted and inserted[target][2] == n:
            tail = inserted[target][1]
        elif target is not None:
            tail = pos[target]
        else:
            smpl_kids = [smpl_names[k] for k, q in enumerate(parents) if q == j]
            tail = (
                pos[smpl_kids[0]] if smpl_kids else _leaf_tail(n, pos)
            )  # a skipped child: point at it
        parent = parent_of[n]
        parent_bone = names[parent] if parent else None
        if n in inserted and inserted[n][2] == parent:
            bone, ihead, _ = inserted[n]
            bones.append((bone, parent_bone, ihead, head))
            parent_bone = bone
        bones.append((names[n], parent_bone, head, tail))
    order = {b[0]: i for i, b in enumerate(bones)}
    keys = {b[0]: _depth(b, bones, order) for b in bones}  # (list.sort empties the list meanwhile)
    bones.sort(key=lambda b: keys[b[0]])
    return build(name, bones, rng, fbx_like=fbx_like, matrix_world=matrix_world)


def _depth(bone, bones, order):
    by_name = {b[0]: b for b in bones}
    d, b = 0, bone
    while b[1] is not None:
        b = by_name[b[1]]
        d += 1
    return (d, order[bone[0]])


# The bone names below are the vendors' own (a Mixamo character, the Meshcapade add-on, a Daz
# Genesis figure), written out independently of the add-on's presets (core/rig_presets.py) on
# purpose: the retargeting tests build rigs with these names and check that the presets detect
# and drive them, so the presets are not checked against themselves.
def sided(table: dict) -> dict:
    out = {}
    for j, v in table.items():
        if j.startswith("side_"):
            for side, s, S in (("Left", "l", "L"), ("Right", "r", "R")):
                out[f"{side.lower()}_{j[5:]}"] = v.format(side=side, s=s, S=S)
        else:
            out[j] = v
    return out


MIXAMO = sided(
    {
        "pelvis": "Hips",
        "spine1": "Spine",
        "spine2": "Spine1",
        "spine3": "Spine2",
        "neck": "Neck",
        "head": "Head",
        "side_hip": "{side}UpLeg",
        "side_knee": "{side}Leg",
        "side_ankle": "{side}Foot",
        "side_foot": "{side}ToeBase",
        "side_collar": "{side}Shoulder",
        "side_shoulder": "{side}Arm",
        "side_elbow": "{side}ForeArm",
        "side_wrist": "{side}Hand",
        "side_hand": "{side}HandMiddle1",
    }
)
MESHCAPADE = sided(
    {
        "pelvis": "m_avg_Pelvis",
        "spine1": "m_avg_Spine1",
        "spine2": "m_avg_Spine2",
        "spine3": "m_avg_Spine3",
        "neck": "m_avg_Neck",
        "head": "m_avg_Head",
        "side_hip": "m_avg_{S}_Hip",
        "side_knee": "m_avg_{S}_Knee",
        "side_ankle": "m_avg_{S}_Ankle",
        "side_foot": "m_avg_{S}_Foot",
        "side_collar": "m_avg_{S}_Collar",
        "side_shoulder": "m_avg_{S}_Shoulder",
        "side_elbow": "m_avg_{S}_Elbow",
        "side_wrist": "m_avg_{S}_Wrist",
        "side_hand": "m_avg_{S}_Hand",
    }
)
# The Daz Genesis rig's bone names (lThighBend, lShldrBend, ...), not those of its BVH export
# (the native daz43 convention: lThigh, lShldr, ...).
DAZ = sided(
    {
        "pelvis": "hip",
        "spine1": "abdomenLower",
        "spine2": "abdomenUpper",
        "spine3": "chestLower",
        "neck": "neckLower",
        "head": "head",
        "side_hip": "{s}ThighBend",
        "side_knee": "{s}Shin",
        "side_ankle": "{s}Foot",
        "side_foot": "{s}Toe",
        "side_collar": "{s}Collar",
        "side_shoulder": "{s}ShldrBend",
        "side_elbow": "{s}ForearmBend",
        "side_wrist": "{s}Hand",
        "side_hand": "{s}Mid1",
    }
)


def mixamo(addon, name, rng, prefix="mixamorig:", skip=(), **kw):
    names = {j: prefix + b for j, b in MIXAMO.items()}
    return humanoid(addon, name, names, rng, skip=skip, **kw)


def daz(addon, name, rng, **kw):
    extras = [("chestUpper", "spine3", "neck", 0.5), ("neckUpper", "neck", "head", 0.5)]
    for side, s in (("left", "l"), ("right", "r")):
        extras += [
            (f"{s}ShldrTwist", f"{side}_shoulder", f"{side}_elbow", 0.5),
            (f"{s}ForearmTwist", f"{side}_elbow", f"{side}_wrist", 0.5),
            (f"{s}ThighTwist", f"{side}_hip", f"{side}_knee", 0.5),
        ]
    return humanoid(addon, name, DAZ, rng, extras=extras, **kw)


def cmu_mb(addon, name, rng, **kw):
    """A rig named as CMU's MotionBuilder-friendly BVH takes: the native reader's table of
    that convention (cgspeed_mb31), with the skeleton's Spine1 between Spine and Neck."""
    names = dict(addon.native_loader.native().bvh_convention_joints("cgspeed_mb31"))
    extras = [("Spine1", "spine2", "spine3", 0.5)]
    return humanoid(addon, name, names, rng, extras=extras, **kw)


# --- Rigify ------------------------------------------------------------------------------------
def enable_rigify():
    bpy.ops.preferences.addon_enable(module="rigify")


def metarig(name="metarig", drop_face=True):
    """Rigify's human metarig; the face is dropped (it only slows generation down: its
    100-odd bones take 17 s to generate and play no part in a dance)."""
    for other in bpy.context.selected_objects:
        other.select_set(False)
    bpy.ops.object.armature_human_metarig_add()
    obj = bpy.context.active_object
    obj.name = name
    if drop_face:
        bpy.ops.object.mode_set(mode="EDIT")
        eb = obj.data.edit_bones
        face = eb.get("face")
        if face is not None:
            for b in [face] + list(face.children_recursive):
                eb.remove(b)
        bpy.ops.object.mode_set(mode="OBJECT")
    return obj


def generate_rigify(meta):
    for other in bpy.context.selected_objects:
        other.select_set(False)
    bpy.context.view_layer.objects.active = meta
    meta.select_set(True)
    bpy.ops.pose.rigify_generate()
    rig = bpy.context.active_object
    return rig


def def_skeleton(rig, meta, name="game_skeleton"):
    """The DEF- bones of a generated rig as a plain hierarchy (no constraints, no other
    bones), parented the way game-engine exporters do: a twist segment under its bone, every
    other DEF- bone under the DEF- bone of its metarig parent (its last twist segment)."""
    def_names = [b.name for b in rig.data.bones if b.name.startswith("DEF-")]
    present = set(def_names)
    meta_names = {b.name for b in meta.data.bones}

    def parent_of(n):
        base = n[4:]
        if (
            base not in meta_names
            and base.rsplit(".", 1)[0] in meta_names
            and "DEF-" + base.rsplit(".", 1)[0] in present
        ):
            return "DEF-" + base.rsplit(".", 1)[0]
        mp = meta.data.bones[base].parent if base in meta_names else None
        while mp is not None and "DEF-" + mp.name not in present:
            mp = mp.parent
        if mp is None:
            return None
        twist = f"DEF-{mp.name}.001"
        return (
            twist if twist in present and f"{mp.name}.001" not in meta_names else "DEF-" + mp.name
        )

    bones = [
        (
            n,
            parent_of(n),
            rig.matrix_world @ rig.data.bones[n].head_local,
            rig.matrix_world @ rig.data.bones[n].tail_local,
            rig.data.bones[n],
        )
        for n in def_names
    ]
    arm = bpy.data.armatures.new(name)
    obj = bpy.data.objects.new(name, arm)
    bpy.context.scene.collection.objects.link(obj)
    for other in bpy.context.selected_objects:
        other.select_set(False)
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    rolls = {}
    # Copy the rolls exactly: read them from the generated rig's edit bones.
    bpy.context.view_layer.objects.active = rig
    bpy.ops.object.mode_set(mode="EDIT")
    for n in def_names:
        rolls[n] = rig.data.edit_bones[n].roll
    bpy.ops.object.mode_set(mode="OBJECT")
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    edit = {}
    pending = list(bones)
    while pending:
        rest = []
        for n, p, head, tail, _ in pending:
            if p is not None and p not in edit:
                rest.append((n, p, head, tail, _))
                continue
            b = arm.edit_bones.new(n)
            b.head, b.tail, b.roll = head, tail, rolls[n]
            if p is not None:
                b.parent = edit[p]
            edit[n] = b
        if len(rest) == len(pending):
            raise RuntimeError(f"def_skeleton: cannot place {[r[0] for r in rest][:5]}")
        pending = rest
    bpy.ops.object.mode_set(mode="OBJECT")
    for pb in obj.pose.bones:
        pb.rotation_mode = "QUATERNION"
    return obj


# Rigs no preset names (the mapping engine maps them by hierarchy and rest pose): Unreal's
# mannequin, a VRoid/VRM humanoid, Auto-Rig Pro's deform bones; written out as those tools name
# their bones.
UNREAL = sided(
    {
        "pelvis": "pelvis",
        "spine1": "spine_01",
        "spine2": "spine_02",
        "spine3": "spine_03",
        "neck": "neck_01",
        "head": "head",
        "side_hip": "thigh_{s}",
        "side_knee": "calf_{s}",
        "side_ankle": "foot_{s}",
        "side_foot": "ball_{s}",
        "side_collar": "clavicle_{s}",
        "side_shoulder": "upperarm_{s}",
        "side_elbow": "lowerarm_{s}",
        "side_wrist": "hand_{s}",
        "side_hand": "middle_01_{s}",
    }
)
VROID = sided(
    {
        "pelvis": "J_Bip_C_Hips",
        "spine1": "J_Bip_C_Spine",
        "spine2": "J_Bip_C_Chest",
        "spine3": "J_Bip_C_UpperChest",
        "neck": "J_Bip_C_Neck",
        "head": "J_Bip_C_Head",
        "side_hip": "J_Bip_{S}_UpperLeg",
        "side_knee": "J_Bip_{S}_LowerLeg",
        "side_ankle": "J_Bip_{S}_Foot",
        "side_foot": "J_Bip_{S}_ToeBase",
        "side_collar": "J_Bip_{S}_Shoulder",
        "side_shoulder": "J_Bip_{S}_UpperArm",
        "side_elbow": "J_Bip_{S}_LowerArm",
        "side_wrist": "J_Bip_{S}_Hand",
        "side_hand": "J_Bip_{S}_Middle1",
    }
)
AUTO_RIG_PRO = sided(
    {
        "pelvis": "root.x",
        "spine1": "spine_01.x",
        "spine2": "spine_02.x",
        "spine3": "spine_03.x",
        "neck": "neck.x",
        "head": "head.x",
        "side_hip": "thigh_stretch.{s}",
        "side_knee": "leg_stretch.{s}",
        "side_ankle": "foot.{s}",
        "side_foot": "toes_01.{s}",
        "side_collar": "shoulder.{s}",
        "side_shoulder": "arm_stretch.{s}",
        "side_elbow": "forearm_stretch.{s}",
        "side_wrist": "hand.{s}",
        "side_hand": "c_middle1_base.{s}",
    }
)


def unreal(addon, name, rng, **kw):
    """Unreal's mannequin as an FBX import (centimetres, Y-up bones under a rotated object),
    twist bones along the upper arms and thighs."""
    extras = []
    for side, s in (("left", "l"), ("right", "r")):
        extras += [
            (f"upperarm_twist_01_{s}", f"{side}_shoulder", f"{side}_elbow", 0.5),
            (f"thigh_twist_01_{s}", f"{side}_hip", f"{side}_knee", 0.5),
        ]
    return humanoid(addon, name, UNREAL, rng, extras=extras, fbx_like=True, **kw)


def vroid(addon, name, rng, **kw):
    return humanoid(addon, name, VROID, rng, **kw)


def auto_rig_pro(addon, name, rng, **kw):
    extras = []
    for side, s in (("left", "l"), ("right", "r")):
        extras += [
            (f"arm_twist.{s}", f"{side}_shoulder", f"{side}_elbow", 0.4),
            (f"forearm_twist.{s}", f"{side}_elbow", f"{side}_wrist", 0.6),
        ]
    return humanoid(addon, name, AUTO_RIG_PRO, rng, extras=extras, **kw)
