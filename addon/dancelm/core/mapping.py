"""Rig mapping: which bone of an armature drives each SMPL joint.

A preset lists, per SMPL joint, the bone names a rig family uses for it. Names are
compared after normalising (case, separators, a namespace such as "mixamorig:" and the
preset's own prefixes), so "L_Hip", "l_hip" and "m_avg_L_Hip" all match. Adding a rig
family (Mixamo, Rigify, ...) is adding one entry to PRESETS; detect() picks the preset
that maps the most joints and reports what it could not map, and which other presets came
close, so a partial or ambiguous match is shown rather than guessed silently.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field

SMPL_JOINTS = (
    "pelvis", "left_hip", "right_hip", "spine1", "left_knee", "right_knee", "spine2",
    "left_ankle", "right_ankle", "spine3", "left_foot", "right_foot", "neck", "left_collar",
    "right_collar", "head", "left_shoulder", "right_shoulder", "left_elbow", "right_elbow",
    "left_wrist", "right_wrist", "left_hand", "right_hand",
)

# Meshcapade's SMPL add-on (and SMPL's FBX files) name the joints "Pelvis", "L_Hip", ...
_MESHCAPADE = {
    "pelvis": "Pelvis", "left_hip": "L_Hip", "right_hip": "R_Hip", "spine1": "Spine1",
    "left_knee": "L_Knee", "right_knee": "R_Knee", "spine2": "Spine2", "left_ankle": "L_Ankle",
    "right_ankle": "R_Ankle", "spine3": "Spine3", "left_foot": "L_Foot", "right_foot": "R_Foot",
    "neck": "Neck", "left_collar": "L_Collar", "right_collar": "R_Collar", "head": "Head",
    "left_shoulder": "L_Shoulder", "right_shoulder": "R_Shoulder", "left_elbow": "L_Elbow",
    "right_elbow": "R_Elbow", "left_wrist": "L_Wrist", "right_wrist": "R_Wrist",
    "left_hand": "L_Hand", "right_hand": "R_Hand",
}


@dataclass(frozen=True)
class Preset:
    name: str
    description: str
    joints: dict  # SMPL joint -> tuple of candidate bone names
    prefixes: tuple = ()  # stripped from bone names before comparing (after any "ns:")


PRESETS: dict[str, Preset] = {}


def add_preset(preset: Preset) -> None:
    unknown = set(preset.joints) - set(SMPL_JOINTS)
    if unknown:
        raise ValueError(f"preset {preset.name}: unknown SMPL joints {sorted(unknown)}")
    PRESETS[preset.name] = preset


add_preset(Preset(
    name="SMPL",
    description="SMPL joint names (smplx: pelvis, left_hip, ...) and the Meshcapade SMPL "
                "add-on's (Pelvis, L_Hip, ...)",
    joints={j: (j, _MESHCAPADE[j]) for j in SMPL_JOINTS},
    prefixes=("m_avg_", "f_avg_", "smpl_", "smplx_"),
))


def normalise(name: str, prefixes: tuple = ()) -> str:
    """Bone name as compared: no namespace ("ns:"), no preset prefix, lower case, no
    separators."""
    n = name.split(":")[-1].lower()
    for p in prefixes:
        if n.startswith(p.lower()):
            n = n[len(p):]
            break
    return re.sub(r"[\s_.\-]", "", n)


@dataclass
class RigMapping:
    preset: str                      # preset name ("" when nothing matched)
    bones: dict                      # SMPL joint -> bone name, mapped joints only
    missing: list = field(default_factory=list)       # SMPL joints with no bone
    alternatives: list = field(default_factory=list)  # (preset, joints mapped), others that matched

    @property
    def count(self) -> int:
        return len(self.bones)

    def rig_joints(self) -> list:
        """One bone name (or "") per SMPL joint in SMPL order, as the native Retarget expects."""
        return [self.bones.get(j, "") for j in SMPL_JOINTS]

    def summary(self) -> str:
        if not self.preset:
            return "no known rig"
        text = f"{self.preset}: {self.count} of {len(SMPL_JOINTS)} joints"
        if self.alternatives:
            text += " (also close: " + ", ".join(f"{p} {n}" for p, n in self.alternatives) + ")"
        return text


def map_with_preset(bone_names, preset: Preset) -> RigMapping:
    by_key: dict[str, str] = {}
    for b in bone_names:
        by_key.setdefault(normalise(b, preset.prefixes), b)
    bones = {}
    used = set()
    for joint in SMPL_JOINTS:
        for candidate in preset.joints.get(joint, ()):
            b = by_key.get(normalise(candidate, preset.prefixes))
            if b is not None and b not in used:
                bones[joint] = b
                used.add(b)
                break
    missing = [j for j in SMPL_JOINTS if j not in bones]
    return RigMapping(preset.name, bones, missing)


def detect(bone_names) -> RigMapping:
    """The preset that maps the most joints of a rig with these bone names."""
    bone_names = list(bone_names)
    results = sorted((map_with_preset(bone_names, p) for p in PRESETS.values()),
                     key=lambda m: -m.count)
    if not results or results[0].count == 0:
        return RigMapping("", {}, list(SMPL_JOINTS))
    best = results[0]
    best.alternatives = [(m.preset, m.count) for m in results[1:] if m.count >= max(1, best.count // 2)]
    return best


def mapping_for(bone_names, preset_name: str = "") -> RigMapping:
    """The mapping with a named preset, or auto-detected when `preset_name` is empty."""
    if not preset_name or preset_name == "AUTO":
        return detect(bone_names)
    if preset_name not in PRESETS:
        raise ValueError(f"unknown rig preset '{preset_name}' (known: {', '.join(sorted(PRESETS))})")
    return map_with_preset(list(bone_names), PRESETS[preset_name])
