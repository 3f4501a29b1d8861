"""Bone-name lists of the rig families the presets knew before the mapping engine, written out
here independently of the presets: the golden file tests/fixtures/mapping_golden.json holds
what core/mapping.detect made of each one with the presets of that time, and
test_mapping_golden.py holds the engine to it (same preset, same bones, same chains, positions,
settings, root motion, missing joints, alternatives and notes).

Regenerate the golden file only on purpose (a deliberate change of a preset):
    python tests/python/mapping_golden_rigs.py > tests/fixtures/mapping_golden.json
"""

from __future__ import annotations

SIDES = (("left", "Left", "l", "L"), ("right", "Right", "r", "R"))


def _sided(fmt: str) -> list:
    return [fmt.format(side=side, Side=Side, s=s, S=S, x=S.lower()) for side, Side, s, S in SIDES]


def _limbs(*fmts) -> list:
    out = []
    for f in fmts:
        out += _sided(f)
    return out


MIXAMO = ["Hips", "Spine", "Spine1", "Spine2", "Neck", "Head", "HeadTop_End"] + _limbs(
    "{Side}UpLeg",
    "{Side}Leg",
    "{Side}Foot",
    "{Side}ToeBase",
    "{Side}Toe_End",
    "{Side}Shoulder",
    "{Side}Arm",
    "{Side}ForeArm",
    "{Side}Hand",
    "{Side}HandMiddle1",
    "{Side}HandMiddle2",
    "{Side}HandIndex1",
    "{Side}HandThumb1",
)

SMPL = [
    "pelvis",
    "left_hip",
    "right_hip",
    "spine1",
    "left_knee",
    "right_knee",
    "spine2",
    "left_ankle",
    "right_ankle",
    "spine3",
    "left_foot",
    "right_foot",
    "neck",
    "left_collar",
    "right_collar",
    "head",
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_wrist",
    "right_wrist",
    "left_hand",
    "right_hand",
]

MESHCAPADE = ["Pelvis", "Spine1", "Spine2", "Spine3", "Neck", "Head"] + _limbs(
    "{S}_Hip",
    "{S}_Knee",
    "{S}_Ankle",
    "{S}_Foot",
    "{S}_Collar",
    "{S}_Shoulder",
    "{S}_Elbow",
    "{S}_Wrist",
    "{S}_Hand",
)

RIGIFY_META = [
    "spine",
    "spine.001",
    "spine.002",
    "spine.003",
    "spine.004",
    "spine.005",
    "spine.006",
    "face",
    "pelvis.L",
    "pelvis.R",
    "breast.L",
    "breast.R",
] + _limbs(
    "thigh.{S}",
    "shin.{S}",
    "foot.{S}",
    "toe.{S}",
    "heel.02.{S}",
    "shoulder.{S}",
    "upper_arm.{S}",
    "forearm.{S}",
    "hand.{S}",
    "palm.01.{S}",
    "f_index.01.{S}",
    "f_middle.01.{S}",
    "f_middle.02.{S}",
    "thumb.01.{S}",
)

RIGIFY_DEF = [
    "DEF-spine",
    "DEF-spine.001",
    "DEF-spine.002",
    "DEF-spine.003",
    "DEF-spine.004",
    "DEF-spine.005",
    "DEF-spine.006",
    "DEF-pelvis.L",
    "DEF-pelvis.R",
] + _limbs(
    "DEF-thigh.{S}",
    "DEF-thigh.{S}.001",
    "DEF-shin.{S}",
    "DEF-shin.{S}.001",
    "DEF-foot.{S}",
    "DEF-toe.{S}",
    "DEF-shoulder.{S}",
    "DEF-upper_arm.{S}",
    "DEF-upper_arm.{S}.001",
    "DEF-forearm.{S}",
    "DEF-forearm.{S}.001",
    "DEF-hand.{S}",
    "DEF-f_middle.01.{S}",
    "DEF-f_middle.02.{S}",
)

# A generated Rigify rig holds its controls, its MCH- and ORG- bones and the DEF- skeleton.
RIGIFY_GENERATED = (
    [
        "root",
        "torso",
        "MCH-torso.parent",
        "chest",
        "hips",
        "spine_fk",
        "spine_fk.001",
        "spine_fk.002",
        "spine_fk.003",
        "tweak_spine",
        "tweak_spine.001",
        "neck",
        "head",
        "MCH-spine",
        "MCH-spine.001",
        "ORG-spine",
        "ORG-spine.001",
        "ORG-spine.002",
        "ORG-spine.003",
        "ORG-spine.004",
        "ORG-spine.005",
        "ORG-spine.006",
    ]
    + _limbs(
        "thigh_fk.{S}",
        "shin_fk.{S}",
        "foot_fk.{S}",
        "toe_fk.{S}",
        "thigh_ik.{S}",
        "foot_ik.{S}",
        "thigh_parent.{S}",
        "shoulder.{S}",
        "upper_arm_fk.{S}",
        "forearm_fk.{S}",
        "hand_fk.{S}",
        "upper_arm_ik.{S}",
        "hand_ik.{S}",
        "upper_arm_parent.{S}",
        "ORG-thigh.{S}",
        "ORG-shin.{S}",
        "ORG-foot.{S}",
        "ORG-toe.{S}",
        "ORG-shoulder.{S}",
        "ORG-upper_arm.{S}",
        "ORG-forearm.{S}",
        "ORG-hand.{S}",
        "f_middle.01.{S}",
        "ORG-f_middle.01.{S}",
    )
    + RIGIFY_DEF
)

DAZ_GENESIS = [
    "hip",
    "pelvis",
    "abdomenLower",
    "abdomenUpper",
    "chestLower",
    "chestUpper",
    "neckLower",
    "neckUpper",
    "head",
] + _limbs(
    "{s}ThighBend",
    "{s}ThighTwist",
    "{s}Shin",
    "{s}Foot",
    "{s}Metatarsals",
    "{s}Toe",
    "{s}Collar",
    "{s}ShldrBend",
    "{s}ShldrTwist",
    "{s}ForearmBend",
    "{s}ForearmTwist",
    "{s}Hand",
    "{s}Carpal2",
    "{s}Mid1",
    "{s}Mid2",
)

DAZ_BVH = ["hip", "abdomen", "chest", "neck", "head"] + _limbs(
    "{s}Buttock",
    "{s}Thigh",
    "{s}Shin",
    "{s}Foot",
    "{s}Collar",
    "{s}Shldr",
    "{s}ForeArm",
    "{s}Hand",
    "{s}Mid1",
    "{s}Index1",
)

CMU_MB = ["Hips", "LowerBack", "Spine", "Spine1", "Neck", "Neck1", "Head"] + _limbs(
    "{S}HipJoint",
    "{Side}UpLeg",
    "{Side}Leg",
    "{Side}Foot",
    "{Side}ToeBase",
    "{Side}Shoulder",
    "{Side}Arm",
    "{Side}ForeArm",
    "{Side}Hand",
    "{Side}FingerBase",
    "{Side}HandIndex1",
    "{x}thumb",
)

CMU_MAX = ["Hips", "lowerback", "Chest", "Chest2", "lowerneck", "Neck", "Head"] + _limbs(
    "{Side}Hip",
    "{Side}Knee",
    "{Side}Ankle",
    "{Side}Toe",
    "{Side}Collar",
    "{Side}Shoulder",
    "{Side}Elbow",
    "{Side}Wrist",
    "{x}hand",
    "{S}Fingers",
    "{S}Thumb",
)

RIGS = {
    "mixamo": MIXAMO,
    "mixamo_namespace": ["mixamorig:" + b for b in MIXAMO],
    "mixamo_numbered_namespace": ["mixamorig1:" + b for b in MIXAMO],
    "mixamo_no_fingers": [b for b in MIXAMO if "Hand" not in b or b.endswith("Hand")],
    "mixamo_upper_body": [
        b for b in MIXAMO if "Leg" not in b and "Foot" not in b and "Toe" not in b
    ],
    "smpl": SMPL,
    "smpl_prefixed": ["m_avg_" + b for b in MESHCAPADE],
    "meshcapade": MESHCAPADE,
    "rigify_metarig": RIGIFY_META,
    "rigify_def": RIGIFY_DEF,
    "rigify_generated": RIGIFY_GENERATED,
    "daz_genesis": DAZ_GENESIS,
    "daz_bvh": DAZ_BVH,
    "cmu_motionbuilder": CMU_MB,
    "cmu_3dsmax": CMU_MAX,
    "unrelated": ["Bone", "Bone.001", "Bone.002"],
}


def detection(detect, to_dict, names) -> dict:
    """What a detect function makes of a rig, as the golden file holds it."""
    m = detect(names)
    return {
        "map": to_dict(m),
        "missing": list(m.missing),
        "alternatives": [list(a) for a in m.alternatives],
        "notes": list(m.notes),
        "summary": m.summary(),
    }


if __name__ == "__main__":
    import json

    from dancelm.core import mapping, rig_presets  # noqa: F401  (registers the presets)

    golden = {
        name: detection(mapping.detect, mapping.to_dict, bones) for name, bones in RIGS.items()
    }
    print(json.dumps(golden, indent=1, sort_keys=True))
