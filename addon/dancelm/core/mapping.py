"""Rig mapping: which bone of an armature drives each SMPL joint, with what some rig families
need besides (bone chains, position bones, rig settings, the root motion bone, root options);
found by the native mapping engine, and saved to and loaded from JSON (no bpy here:
mapping_store keeps a mapping on the armature object and turns it into the native Retarget's
options).

The engine (native/core/mapping, docs/FORMAT.md "Rig maps") owns the skeleton knowledge: the
rig-family profiles (the presets: SMPL, Mixamo, Rigify, Daz, the CMU names; PRESETS here is
read from it), the name rules and the mapping by hierarchy and rest pose. detect() asks it:
a preset that maps every required joint by name is used as the presets always were (the
preset mapping the most joints, a higher priority winning among those within a few joints of
the best, notes on what else matched); otherwise, given the bones' parents and rest heads, the
engine maps the rig by its structure, each joint with a confidence and a reason, and refuses a
rig that is not a humanoid with the list of what is missing (the mapping then has no bones).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field

from .native_loader import native
from .output_paths import write_via_temporary

SMPL_JOINTS = tuple(native().smpl_joint_names())

FORMAT = "dancelm-rig-map"
VERSION = 1
CHAIN_MODES = ("twist", "bend")


@dataclass(frozen=True)
class Preset:
    """A rig family's names, and what some families need besides (native/core/mapping/
    rig_profiles.cpp says why)."""

    name: str
    description: str
    joints: dict  # SMPL joint -> tuple of candidate bone names
    prefixes: tuple = ()  # stripped from bone names before comparing (after any "ns:")
    chains: dict = None  # SMPL joint -> tuple of bone names (after the driving bone)
    chain_modes: dict = None  # SMPL joint -> "twist" | "bend" (default twist)
    positions: dict = None  # SMPL joint -> bone name marking its place
    settings: dict = None  # bone name -> {custom property: value}
    follows: dict = None  # bone -> bone whose transform a constraint makes it copy
    root_motion: str = ""  # bone keyed with the root translation ("": the hierarchy's top bone)
    priority: int = 0  # among presets mapping nearly as many joints, the higher one wins
    note: str = ""


# The engine's profiles, in the order it tries them.
PRESETS: dict[str, Preset] = {p["name"]: Preset(**p) for p in native().rig_profiles()}


@dataclass
class Mapping:
    preset: str  # preset name ("" when mapped by structure or nothing matched)
    bones: dict  # SMPL joint -> bone name, mapped joints only
    missing: list = field(default_factory=list)  # SMPL joints with no bone
    alternatives: list = field(default_factory=list)  # (preset, joints mapped), others that matched
    chains: dict = field(default_factory=dict)  # SMPL joint -> [bone, ...] after its bone
    chain_modes: dict = field(default_factory=dict)  # SMPL joint -> "twist" | "bend"
    positions: dict = field(default_factory=dict)  # SMPL joint -> bone marking its place
    settings: dict = field(default_factory=dict)  # bone -> {custom property: value}
    follows: dict = field(default_factory=dict)  # bone -> bone whose transform it copies
    root_motion: str = ""  # bone keyed with the root translation
    in_place: bool = False
    scale_root: bool = True
    source: str = "auto"  # "auto", "preset", "stored", "file"
    notes: list = field(default_factory=list)
    method: str = ""  # the engine's: "preset", "structure" or "" (not from the engine)
    confidence: dict = field(default_factory=dict)  # SMPL joint -> 0..1
    reasons: dict = field(default_factory=dict)  # SMPL joint -> why this bone
    warnings: list = field(default_factory=list)

    @property
    def count(self) -> int:
        return len(self.bones)

    @property
    def name(self) -> str:
        """The preset, or how the engine found the map when no preset did."""
        if self.preset:
            return self.preset
        return "mapped by hierarchy" if self.method == "structure" and self.bones else ""

    def rig_joints(self) -> list:
        """One bone name (or "") per SMPL joint in SMPL order, as the native Retarget expects."""
        return [self.bones.get(j, "") for j in SMPL_JOINTS]

    def keyed_bones(self) -> list:
        """Bones that receive rotation keys: the driving bones and their chains."""
        out = list(self.bones.values())
        for joint in SMPL_JOINTS:
            out.extend(self.chains.get(joint, ()))
        return out

    def summary(self) -> str:
        if not self.name:
            return "no known rig"
        text = f"{self.name}: {self.count} of {len(SMPL_JOINTS)} joints"
        if self.alternatives:
            text += " (also close: " + ", ".join(f"{p} {n}" for p, n in self.alternatives) + ")"
        if self.source == "stored":
            text += " [kept on the armature]"
        return text

    def short_summary(self) -> str:
        """ "Mixamo, 23/24 joints (kept)": the main panel's one line."""
        if not self.name:
            return "no known rig"
        kept = " (kept)" if self.source == "stored" else ""
        return f"{self.name}, {self.count}/{len(SMPL_JOINTS)} joints{kept}"

    def missing_note(self) -> str:
        if not self.missing:
            return ""
        return (
            f"not on this rig: {', '.join(self.missing)} (left at rest when reading keys, not "
            "written when writing)"
        )


def _from_native(d: dict, source: str) -> Mapping:
    return Mapping(
        d["preset"],
        dict(d["bones"]),
        list(d["missing"]),
        [tuple(a) for a in d["alternatives"]],
        {j: list(c) for j, c in d["chains"].items()},
        dict(d["chain_modes"]),
        dict(d["positions"]),
        {b: dict(v) for b, v in d["settings"].items()},
        dict(d["follows"]),
        d["root_motion"],
        source=source,
        notes=list(d["notes"]),
        method=d.get("method", "preset" if d["preset"] else ""),
        confidence=dict(d.get("confidence", {})),
        reasons=dict(d.get("reasons", {})),
        warnings=list(d.get("warnings", [])),
    )


def resolve(bone_names, preset: Preset) -> Mapping:
    """The mapping of a preset on a rig with these bones (chains and position bones kept only
    where the rig has them; a bone drives one joint at most)."""
    d = native().resolve_rig_profile(list(bone_names), preset.name, missing_note=False)
    return _from_native(d, "preset")


def detect(bone_names, parents=None, heads=None) -> Mapping:
    """The engine's mapping of a rig: by a preset when one maps every required joint by name,
    else, with `parents` (one index per bone, -1 for a root) and `heads` (the bones' rest
    heads, (N, 3)), by its hierarchy and rest pose (see the module notes)."""
    if parents is None or heads is None:
        d = native().map_rig(list(bone_names))
    else:
        d = native().map_rig(list(bone_names), list(parents), heads)
    return _from_native(d, "auto")


def mapping_for(bone_names, preset_name: str = "", parents=None, heads=None) -> Mapping:
    """The mapping with a named preset, or the engine's (detect) when `preset_name` is empty or
    "AUTO"; raises ValueError for an unknown preset."""
    if not preset_name or preset_name == "AUTO":
        return detect(bone_names, parents, heads)
    if preset_name not in PRESETS:
        raise ValueError(
            f"unknown rig preset '{preset_name}' (known: {', '.join(sorted(PRESETS))})"
        )
    return _from_native(native().resolve_rig_profile(list(bone_names), preset_name), "preset")


# --- JSON form ---------------------------------------------------------------------------
def to_dict(m: Mapping) -> dict:
    joints = {}
    for j in SMPL_JOINTS:
        if j not in m.bones:
            continue
        entry = {"bone": m.bones[j]}
        if m.chains.get(j):
            entry["chain"] = list(m.chains[j])
            entry["chain_mode"] = m.chain_modes.get(j, "twist")
        if m.positions.get(j):
            entry["position"] = m.positions[j]
        if j in m.confidence:
            entry["confidence"] = round(float(m.confidence[j]), 3)
            entry["reason"] = m.reasons.get(j, "")
        joints[j] = entry
    return {
        "format": FORMAT,
        "version": VERSION,
        "preset": m.preset,
        "in_place": bool(m.in_place),
        "scale_root": bool(m.scale_root),
        "joints": joints,
        "settings": m.settings,
        "follows": m.follows,
        "root_motion": m.root_motion,
    }


def from_dict(d: dict, bone_names=None, source: str = "file", what: str = "rig map") -> Mapping:
    """A mapping from its JSON form; with `bone_names`, every bone must exist on the rig.
    Raises ValueError naming the field that is wrong."""
    if not isinstance(d, dict) or d.get("format") != FORMAT:
        raise ValueError(f'{what}: not a DanceLM rig map (expected "format": "{FORMAT}")')
    if isinstance(d.get("version"), bool) or d.get("version") != VERSION:
        raise ValueError(
            f"{what}: version {d.get('version')!r} is not supported (expected {VERSION})"
        )
    joints = d.get("joints")
    if not isinstance(joints, dict):
        raise ValueError(f'{what}: "joints" must be an object mapping SMPL joint names to bones')
    names = set(bone_names) if bone_names is not None else None
    preset = d.get("preset")
    if preset not in (None, "") and not isinstance(preset, str):
        raise ValueError(f'{what}: "preset" must be a preset name')
    m = Mapping(
        preset or "",
        {},
        [],
        source=source,
        in_place=bool(d.get("in_place", False)),
        scale_root=bool(d.get("scale_root", True)),
    )

    def bone(value, field_name):
        if not isinstance(value, str) or not value:
            raise ValueError(f"{what}: {field_name} must be a bone name")
        if names is not None and value not in names:
            raise ValueError(f"{what}: {field_name} is '{value}', which the armature does not have")
        return value

    for joint, entry in joints.items():
        if joint not in SMPL_JOINTS:
            raise ValueError(
                f"{what}: '{joint}' is not an SMPL joint (expected one of {', '.join(SMPL_JOINTS)})"
            )
        if isinstance(entry, str):
            entry = {"bone": entry}
        if not isinstance(entry, dict):
            raise ValueError(f"{what}: joints.{joint} must be a bone name or an object")
        if entry.get("bone") in (None, ""):  # a joint left unmapped
            continue
        m.bones[joint] = bone(entry.get("bone"), f"joints.{joint}.bone")
        chain = entry.get("chain", [])
        if not isinstance(chain, list):
            raise ValueError(f"{what}: joints.{joint}.chain must be a list of bone names")
        if chain:
            m.chains[joint] = [bone(b, f"joints.{joint}.chain[{i}]") for i, b in enumerate(chain)]
            mode = entry.get("chain_mode", "twist")
            if mode not in CHAIN_MODES:
                raise ValueError(
                    f"{what}: joints.{joint}.chain_mode is '{mode}', expected one of {CHAIN_MODES}"
                )
            m.chain_modes[joint] = mode
        if entry.get("position") not in (None, ""):
            m.positions[joint] = bone(entry["position"], f"joints.{joint}.position")
        if isinstance(entry.get("confidence"), (int, float)):
            m.confidence[joint] = float(entry["confidence"])
            m.reasons[joint] = str(entry.get("reason", ""))
    settings = d.get("settings", {})
    if not isinstance(settings, dict) or not all(isinstance(v, dict) for v in settings.values()):
        raise ValueError(f'{what}: "settings" must map bone names to {{property: value}} objects')
    m.settings = {b: dict(v) for b, v in settings.items() if names is None or b in names}
    follows = d.get("follows")
    follows = {} if follows is None else follows
    if not isinstance(follows, dict):
        raise ValueError(f'{what}: "follows" must map bone names to the bone each one copies')
    m.follows = {bone(b, f"follows key '{b}'"): bone(f, f"follows.{b}") for b, f in follows.items()}
    if d.get("root_motion") not in (None, ""):  # optional: older files key the top bone
        m.root_motion = bone(d["root_motion"], "root_motion")
    used = {}
    for joint in SMPL_JOINTS:
        for b in [m.bones.get(joint)] + list(m.chains.get(joint, [])):
            if b is None:
                continue
            if b in used:
                raise ValueError(f"{what}: bone '{b}' is used for both {used[b]} and {joint}")
            used[b] = joint
    if "pelvis" not in m.bones:  # the root of every retarget (docs/FORMAT.md, "Rig maps")
        raise ValueError(f"{what}: the map must name the bone that drives the pelvis")
    m.missing = [j for j in SMPL_JOINTS if j not in m.bones]
    if m.missing:
        m.notes.append(m.missing_note())
    return m


def save_json(path: str, m: Mapping) -> None:
    path = os.path.abspath(path)
    with write_via_temporary(path) as tmp, open(tmp, "w", encoding="utf-8") as f:
        json.dump(to_dict(m), f, indent=1)
        f.write("\n")


def load_json(path: str, bone_names=None) -> Mapping:
    try:
        with open(path, encoding="utf-8") as f:
            d = json.load(f)
    except OSError as e:
        raise ValueError(f"{path}: cannot read ({e.strerror})") from None
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: not JSON ({e.msg} at line {e.lineno})") from None
    return from_dict(d, bone_names, source="file", what=path)
