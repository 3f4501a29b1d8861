"""Rig presets: SMPL (and the Meshcapade add-on's names), Mixamo, Rigify (metarig, generated
FK controls, DEF- deform skeleton), the CMU BVH conventions
(native/core/bvh/bvh_conventions.cpp) and Daz/Genesis.

Beyond the names, a mapping.Preset holds what some rig families need (see retarget.h):
- chains: further bones sharing an SMPL joint's rotation (Daz's bend/twist bones, a neck
  of two bones), with how they share it ("twist": swing on the first bone, twist spread,
  directions exact; "bend": the whole rotation spread);
- positions: the bone whose head marks an SMPL joint's place when the keyed control sits
  elsewhere (Rigify's torso pivots in the belly: its ORG- bones mark the joints);
- settings: custom properties the rig must have for the keys to drive it (a generated
  Rigify rig's limbs switched to FK, its neck and head following the chest);
- follows: bones a constraint makes copy another bone's transform, so that they move as
  its children (a generated Rigify rig's arm hangs from ORG-shoulder.L, which copies the
  shoulder.L control);
- root_motion: the bone that takes the root translation keys when the top of the rig's
  hierarchy is not one an animator touches (a generated Rigify rig's top bone is the
  hidden MCH-torso.parent; its body control is torso, the master control root);
- priority: among presets mapping nearly as many joints, the higher one wins (a generated
  Rigify rig also holds a complete DEF- skeleton, but keys there are overridden by its
  constraints, so the FK controls must win).
Importing this module registers the presets in mapping.PRESETS.
"""

from __future__ import annotations

from .mapping import SMPL_JOINTS, Preset, add_preset
from .native_loader import native


def _sided(table: dict) -> dict:
    """Expands "left_x"/"right_x" entries whose names hold "{s}"/"{S}"/"{side}" into both
    sides: {s} -> l/r, {S} -> L/R, {side} -> Left/Right."""
    out = {}
    for joint, names in table.items():
        if isinstance(names, str):
            names = (names,)
        if joint.startswith("side_"):
            base = joint[len("side_") :]
            for side, s, S in (("Left", "l", "L"), ("Right", "r", "R")):
                out[f"{side.lower()}_{base}"] = tuple(n.format(s=s, S=S, side=side) for n in names)
        else:
            out[joint] = tuple(names)
    return out


def _with_candidates(table: dict, more: dict) -> dict:
    """`table` with the names of `more` appended to each joint's candidates (once each)."""
    out = dict(table)
    for joint, names in more.items():
        out[joint] = out.get(joint, ()) + tuple(n for n in names if n not in out.get(joint, ()))
    return out


# --- SMPL: its own joint names (dancelm_native.smpl_joint_names) and the Meshcapade SMPL
# add-on's (and SMPL's FBX files'): "Pelvis", "L_Hip", ... --------------------------------------
_MESHCAPADE = _sided(
    {
        "pelvis": "Pelvis",
        "spine1": "Spine1",
        "spine2": "Spine2",
        "spine3": "Spine3",
        "neck": "Neck",
        "head": "Head",
        "side_hip": "{S}_Hip",
        "side_knee": "{S}_Knee",
        "side_ankle": "{S}_Ankle",
        "side_foot": "{S}_Foot",
        "side_collar": "{S}_Collar",
        "side_shoulder": "{S}_Shoulder",
        "side_elbow": "{S}_Elbow",
        "side_wrist": "{S}_Wrist",
        "side_hand": "{S}_Hand",
    }
)
add_preset(
    Preset(
        name="SMPL",
        description="SMPL joint names (smplx: pelvis, left_hip, ...) and the Meshcapade SMPL "
        "add-on's (Pelvis, L_Hip, ...)",
        joints={j: (j,) + _MESHCAPADE[j] for j in SMPL_JOINTS},
        prefixes=("m_avg_", "f_avg_", "smpl_", "smplx_"),
    )
)

# --- Mixamo (mixamorig:Hips ...; the namespace is optional, see mapping.normalise) -------
add_preset(
    Preset(
        name="Mixamo",
        description=(
            "Mixamo characters (mixamorig:Hips, mixamorig:LeftUpLeg, ...; "
            "with or without the prefix)"
        ),
        joints=_sided(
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
        ),
        prefixes=("mixamorig",),
    )
)

# --- Rigify human metarig (bpy.ops.object.armature_human_metarig_add) ------------------------
_RIGIFY_SPINE = {
    "pelvis": "spine",
    "spine1": "spine.001",
    "spine2": "spine.002",
    "spine3": "spine.003",
    "neck": "spine.004",
    "head": "spine.006",
}
_RIGIFY_LIMBS = {
    "side_hip": "thigh.{S}",
    "side_knee": "shin.{S}",
    "side_ankle": "foot.{S}",
    "side_foot": "toe.{S}",
    "side_collar": "shoulder.{S}",
    "side_shoulder": "upper_arm.{S}",
    "side_elbow": "forearm.{S}",
    "side_wrist": "hand.{S}",
    "side_hand": "f_middle.01.{S}",
}
add_preset(
    Preset(
        name="Rigify metarig",
        description="Rigify's human metarig (spine, spine.001, ..., thigh.L, upper_arm.L, ...)",
        joints=_sided({**_RIGIFY_SPINE, **_RIGIFY_LIMBS}),
        chains={"neck": ("spine.005",)},
    )
)

# --- Rigify deform skeleton (DEF- bones, as exported to game engines) -----------------------
_def = {
    j: tuple("DEF-" + n for n in names)
    for j, names in _sided({**_RIGIFY_SPINE, **_RIGIFY_LIMBS}).items()
}
add_preset(
    Preset(
        name="Rigify DEF",
        description=(
            "Rigify's deform bones (DEF-spine, DEF-thigh.L, DEF-upper_arm.L, ...), "
            "e.g. a game-engine export"
        ),
        joints=_def,
        chains={
            "neck": ("DEF-spine.005",),
            **{
                f"{side}_{j}": (f"DEF-{b}.{S}.001",)
                for side, S in (("left", "L"), ("right", "R"))
                for j, b in (
                    ("hip", "thigh"),
                    ("knee", "shin"),
                    ("shoulder", "upper_arm"),
                    ("elbow", "forearm"),
                )
            },
        },
    )
)

# --- A generated Rigify rig: keys go on the FK controls --------------------------------------
# The torso control pivots between spine.001 and spine.002 and carries the upper spine; the
# lower spine hangs from it in reverse (spine_fk.001, spine_fk), so SMPL's spine1 drives the
# torso and the pelvis drives spine_fk. The ORG- bones (the metarig's bones, which follow the
# controls) mark where each joint is.
_fk_controls = _sided(
    {
        "pelvis": "spine_fk",
        "spine1": "torso",
        "spine2": "spine_fk.002",
        "spine3": "spine_fk.003",
        "neck": "neck",
        "head": "head",
        "side_hip": "thigh_fk.{S}",
        "side_knee": "shin_fk.{S}",
        "side_ankle": "foot_fk.{S}",
        "side_foot": "toe_fk.{S}",
        "side_collar": "shoulder.{S}",
        "side_shoulder": "upper_arm_fk.{S}",
        "side_elbow": "forearm_fk.{S}",
        "side_wrist": "hand_fk.{S}",
    }
)
_fk_positions = {
    j: "ORG-" + n[0]
    for j, n in _sided({**_RIGIFY_SPINE, **_RIGIFY_LIMBS}).items()
    if j in _fk_controls
}
add_preset(
    Preset(
        name="Rigify FK",
        description=(
            "A generated Rigify rig: FK controls (torso, spine_fk.*, thigh_fk.L, upper_arm_fk.L, "
            "...) with the limbs switched to FK; the DEF- bones follow"
        ),
        joints=_fk_controls,
        positions=_fk_positions,
        settings={
            "torso": {"neck_follow": 1.0, "head_follow": 1.0},
            **{
                f"{limb}_parent.{S}": {"IK_FK": 1.0, "FK_limb_follow": 0.0}
                for limb in ("thigh", "upper_arm")
                for S in "LR"
            },
        },
        follows={f"ORG-shoulder.{S}": f"shoulder.{S}" for S in "LR"},
        # Rigify's conventions: `root` is the master control that places the whole character
        # (IK targets included), `torso` the body control that carries hips, spine and, with
        # the limbs in FK, the legs and arms: a dancer's travel and bounce go on the torso.
        root_motion="torso",
        priority=1,
        note="fingers are not keyed (the finger controls hang from constrained DEF- bones)",
    )
)


# --- CMU BVH conventions: the native BVH reader's joint names (dancelm_native.
# bvh_convention_joints), so the add-on maps a rig named like a converted CMU file the same way
def _convention(name: str) -> dict:
    """SMPL joint -> (BVH joint name,) of a native BVH convention."""
    return {joint: (bone,) for joint, bone in native().bvh_convention_joints(name).items()}


add_preset(
    Preset(
        name="CMU MotionBuilder",
        description="CMU cgspeed MotionBuilder-friendly BVH names (Hips, LowerBack, Spine, Neck, "
        "Neck1, LeftArm, ...)",
        joints=_convention("cgspeed_mb31"),
    )
)
add_preset(
    Preset(
        name="CMU 3dsMax",
        description="CMU cgspeed 3dsMax-friendly BVH names (Hips, LeftHip, lowerback, Chest, "
        "lowerneck, LeftCollar, ...)",
        joints=_convention("cgspeed_max31"),
    )
)

# --- Daz: Genesis 3/8 (bend/twist bones, two-bone chest and neck) and the 43-joint BVH ---------
add_preset(
    Preset(
        name="Daz Genesis",
        description=(
            "Daz Genesis 3/8 (hip, abdomenLower, chestUpper, neckLower, lShldrBend, lThighBend, "
            "...) and the Daz/SecondLife BVH (hip, abdomen, chest, lShldr, lThigh, ...)"
        ),
        joints=_with_candidates(
            _sided(
                {
                    "pelvis": "hip",
                    "spine1": "abdomenLower",
                    "spine2": ("abdomenUpper", "abdomen2"),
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
            ),
            _convention("daz43"),
        ),
        chains={
            "spine3": ("chestUpper",),
            "neck": ("neckUpper",),
            **{
                f"{side}_{j}": (f"{s}{b}Twist",)
                for side, s in (("left", "l"), ("right", "r"))
                for j, b in (("hip", "Thigh"), ("shoulder", "Shldr"), ("elbow", "Forearm"))
            },
        },
    )
)
