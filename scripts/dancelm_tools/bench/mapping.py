"""Speed of the mapping engine's detection on a large rig: a humanoid with fingers, twist
bones, face, IK and helper bones (about 200 bones), none of a preset's names, so the engine
goes through every profile and then maps it by its hierarchy and rest pose."""

from __future__ import annotations

import statistics
import time

import numpy as np


def big_rig(bones: int = 200):
    """(names, parents, heads) of a humanoid of about `bones` bones (Y up, facing +Z, metres)."""
    names, parents, heads = [], [], []

    def add(name, parent, pos):
        names.append(name)
        parents.append(names.index(parent) if parent else -1)
        heads.append(pos)

    add("Root", None, (0, 0, 0))
    add("Hips", "Root", (0, 1.0, 0))
    spine = ["Hips"]
    for k in range(1, 6):
        add(f"Spine{k}", spine[-1], (0, 1.0 + 0.09 * k, 0))
        spine.append(f"Spine{k}")
    add("Neck", spine[-1], (0, 1.5, 0))
    add("Head", "Neck", (0, 1.62, 0))
    for k in range(40):  # face and hair
        add(f"Face_{k:02d}", "Head", (0.01 * (k % 7 - 3), 1.65 + 0.003 * k, 0.08))
    for side, x in (("L", 1.0), ("R", -1.0)):
        add(f"Clavicle_{side}", spine[-1], (0.03 * x, 1.45, 0))
        add(f"UpperArm_{side}", f"Clavicle_{side}", (0.18 * x, 1.45, 0))
        add(f"UpperArmTwist_{side}", f"UpperArm_{side}", (0.3 * x, 1.45, 0))
        add(f"LowerArm_{side}", f"UpperArm_{side}", (0.45 * x, 1.45, 0))
        add(f"LowerArmTwist_{side}", f"LowerArm_{side}", (0.57 * x, 1.45, 0))
        add(f"Hand_{side}", f"LowerArm_{side}", (0.7 * x, 1.45, 0))
        for f, finger in enumerate(("Thumb", "Index", "Middle", "Ring", "Pinky")):
            parent = f"Hand_{side}"
            for k in range(1, 5):
                add(f"{finger}{k}_{side}", parent, ((0.72 + 0.03 * k) * x, 1.45, 0.04 - 0.02 * f))
                parent = f"{finger}{k}_{side}"
        add(f"UpperLeg_{side}", "Hips", (0.09 * x, 0.95, 0))
        add(f"UpperLegTwist_{side}", f"UpperLeg_{side}", (0.09 * x, 0.75, 0))
        add(f"LowerLeg_{side}", f"UpperLeg_{side}", (0.09 * x, 0.52, 0))
        add(f"Foot_{side}", f"LowerLeg_{side}", (0.09 * x, 0.08, 0))
        add(f"Toes_{side}", f"Foot_{side}", (0.09 * x, 0.02, 0.13))
        add(f"IK_Foot_{side}", "Root", (0.09 * x, 0.08, 0))
        add(f"IK_Hand_{side}", "Root", (0.7 * x, 1.45, 0))
    k = 0
    while len(names) < bones:  # helper bones (jiggle, props)
        add(f"Jiggle_{k:02d}", spine[2], (0.0, 1.2, 0.1 + 0.001 * k))
        k += 1
    return names, parents, np.array(heads, dtype=np.float64)


def run(bones: int = 200, repeats: int = 21) -> dict:
    from dancelm.core.native_loader import native

    dn = native()
    names, parents, heads = big_rig(bones)
    result = dn.map_rig(names, parents, heads)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        dn.map_rig(names, parents, heads)
        times.append(time.perf_counter() - start)
    return {
        "bones": len(names),
        "method": result["method"],
        "mapped": len(result["bones"]),
        "median_ms": 1000 * statistics.median(times),
        "max_ms": 1000 * max(times),
        "repeats": repeats,
    }
