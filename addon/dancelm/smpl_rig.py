"""Builds an armature with SMPL's joint names and proportions (the neutral body's rest
offsets, in Blender's axes: Z up, facing -Y), standing on the ground at the origin.
Used by the demo, the headless tests and anyone who wants a rig that maps 1:1 onto SMPL.
"""

from __future__ import annotations

import bpy
import numpy as np

from .core.native_loader import native

# Children that continue a branching joint's chain (its bone points at them).
_PRIMARY_CHILD = {"pelvis": "spine1", "spine3": "neck"}
# Leaf bones point along these directions (Blender axes), with these lengths (metres).
_LEAF_TAILS = {
    "head": ((0, 0, 1), 0.2),
    "left_foot": ((0, -1, 0), 0.08),
    "right_foot": ((0, -1, 0), 0.08),
    "left_hand": ((1, 0, 0), 0.08),
    "right_hand": ((-1, 0, 0), 0.08),
}


def smpl_rest_positions_blender() -> dict:
    """SMPL joint name -> rest position in Blender axes, feet on the ground."""
    dn = native()
    names, parents = dn.smpl_joint_names(), dn.smpl_parents()
    offsets = np.asarray(dn.smpl_offsets())
    world = np.zeros((len(names), 3))
    for j, p in enumerate(parents):
        world[j] = offsets[j] + (world[p] if p >= 0 else 0.0)
    blender = np.stack([world[:, 0], -world[:, 2], world[:, 1]], axis=1)
    blender[:, 2] -= blender[:, 2].min() - 0.02
    return {n: blender[j] for j, n in enumerate(names)}


def create_smpl_armature(name: str = "SMPL", collection=None, rotation_mode: str = "QUATERNION"):
    """A new armature object named `name` with the 24 SMPL bones."""
    dn = native()
    names, parents = dn.smpl_joint_names(), dn.smpl_parents()
    pos = smpl_rest_positions_blender()
    children: dict = {}
    for j, p in enumerate(parents):
        if p >= 0:
            children.setdefault(names[p], []).append(names[j])

    arm = bpy.data.armatures.new(name)
    obj = bpy.data.objects.new(name, arm)
    (collection or bpy.context.scene.collection).objects.link(obj)
    view_layer = bpy.context.view_layer
    for other in bpy.context.selected_objects:
        other.select_set(False)
    view_layer.objects.active = obj
    obj.select_set(True)
    bpy.ops.object.mode_set(mode="EDIT")
    edit = {}
    for j, n in enumerate(names):
        b = arm.edit_bones.new(n)
        head = pos[n]
        kids = children.get(n, [])
        if kids:
            tail = pos[_PRIMARY_CHILD.get(n, kids[0])]
        else:
            direction, length = _LEAF_TAILS.get(n, ((0, 0, 1), 0.05))
            if n not in _LEAF_TAILS:  # wrists etc.: continue the parent bone
                d = head - pos[names[parents[j]]]
                direction, length = d / np.linalg.norm(d), 0.06
            tail = head + np.asarray(direction, dtype=float) * length
        b.head = tuple(head)
        b.tail = tuple(tail)
        b.roll = 0.0
        if parents[j] >= 0:
            b.parent = edit[names[parents[j]]]
        edit[n] = b
    bpy.ops.object.mode_set(mode="OBJECT")
    for pb in obj.pose.bones:
        pb.rotation_mode = rotation_mode
    return obj
