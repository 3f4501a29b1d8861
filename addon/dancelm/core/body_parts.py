"""Control by body part: the groups the panel offers, the animator's names for their joints,
and which joints carry keys over the generated range (no bpy here, so it is testable
anywhere).

A group lists SMPL joints; the panel shows those the loaded model can control (its
tokenizer's joints, and "root"), each under the name of the rig's own bone that drives it.
"root" is the whole body's path (the root channels: translation and turning), keyed on the
rig's root motion bone; it sits in the Root group with the pelvis (the hips' tilt), so that
controlling the group gives back the hips bone exactly as keyed.
"""

from __future__ import annotations

from dataclasses import dataclass

ROOT = "root"


@dataclass(frozen=True)
class Group:
    id: str
    label: str
    description: str
    joints: tuple


GROUPS = (
    Group(
        "left_arm",
        "Left arm",
        "The left arm's joints (shoulder, elbow, ...)",
        ("left_collar", "left_shoulder", "left_elbow", "left_wrist", "left_hand"),
    ),
    Group(
        "right_arm",
        "Right arm",
        "The right arm's joints (shoulder, elbow, ...)",
        ("right_collar", "right_shoulder", "right_elbow", "right_wrist", "right_hand"),
    ),
    Group(
        "left_leg",
        "Left leg",
        "The left leg's joints (hip, knee, ankle, ...)",
        ("left_hip", "left_knee", "left_ankle", "left_foot"),
    ),
    Group(
        "right_leg",
        "Right leg",
        "The right leg's joints (hip, knee, ankle, ...)",
        ("right_hip", "right_knee", "right_ankle", "right_foot"),
    ),
    Group(
        "spine",
        "Spine and head",
        "The spine, neck and head",
        ("spine1", "spine2", "spine3", "neck", "head"),
    ),
    Group(
        "root",
        "Root",
        "The whole body's path (translation and turning) and the hips' tilt",
        (ROOT, "pelvis"),
    ),
)
BY_ID = {g.id: g for g in GROUPS}


def members(group: Group, controllable) -> list:
    """The group's joints that the model can control, in the group's order."""
    allowed = set(controllable)
    return [j for j in group.joints if j in allowed]


def bone_name(joint: str, mapping) -> str:
    """The rig's bone for a joint ("" when the rig lacks it); "root" is keyed on the root
    motion bone (the mapping's, or the pelvis's bone at the top of the rig)."""
    if joint == ROOT:
        return getattr(mapping, "root_motion", "") or mapping.bones.get("pelvis", "")
    return mapping.bones.get(joint, "")


def display_name(joint: str, mapping) -> str:
    """What the panel calls a joint: the animator's bone name without a namespace that every
    bone of the rig carries ("LeftForeArm" for "mixamorig:LeftForeArm"; "Path: <bone>" for
    root), the SMPL name where the rig lacks the joint or there is no mapping."""
    bone = bone_name(joint, mapping) if mapping is not None else ""
    bone = bone.split(":")[-1]
    if joint == ROOT:
        return f"Path: {bone}" if bone else "Path"
    return bone or joint


def keyed_joints(
    joints,
    mapping,
    last_rotation_key: dict,
    last_location_key: dict,
    after_frame: float,
    root_bones=(),
) -> list:
    """The joints that carry keys over the generated range: a rotation key on their bone
    or its chain after `after_frame` (the prompt's last frame); for root, a location key
    on one of `root_bones` (the root motion bone, the rig's top bone). last_*_key: bone ->
    frame of its last key."""
    out = []
    for joint in joints:
        if joint == ROOT:
            bones, last = list(root_bones), last_location_key
        elif joint in mapping.bones:
            bones = [mapping.bones[joint]] + list(getattr(mapping, "chains", {}).get(joint, []))
            last = last_rotation_key
        else:
            continue
        if any(last.get(b, float("-inf")) > after_frame for b in bones):
            out.append(joint)
    return out
