"""Rig mapping: which bone of an armature drives each SMPL joint, with what some rig families
need besides (bone chains, position bones, rig settings, the root motion bone, root options);
found from the presets, and saved to and loaded from JSON (no bpy here: mapping_store keeps a
mapping on the armature object and turns it into the native Retarget's options).

A preset lists, per SMPL joint, the bone names a rig family uses for it (rig_presets adds the
families beyond SMPL). Names are compared after normalising (case, separators, a namespace
such as "mixamorig:" and the preset's own prefixes), so "L_Hip", "l_hip" and "m_avg_L_Hip"
all match. Adding a rig family is adding one entry to PRESETS; detect() picks the preset
that maps the most joints, except that a preset with a higher priority wins among those
within PRIORITY_MARGIN joints of the best (a generated Rigify rig maps fully as a DEF-
skeleton too, but only its FK controls can be keyed), and reports what it could not map and
which other presets came close, so a partial or ambiguous match is shown rather than
guessed silently.
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass, field

from .native_loader import native

SMPL_JOINTS = tuple(native().smpl_joint_names())

FORMAT = "dancelm-rig-map"
VERSION = 1
CHAIN_MODES = ("twist", "bend")
# Presets within this many joints of the best one compete by priority.
PRIORITY_MARGIN = 3


@dataclass(frozen=True)
class Preset:
    """A rig family's names, and what some families need besides (rig_presets says why)."""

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


PRESETS: dict[str, Preset] = {}


def add_preset(preset: Preset) -> None:
    unknown = set(preset.joints) - set(SMPL_JOINTS)
    if unknown:
        raise ValueError(f"preset {preset.name}: unknown SMPL joints {sorted(unknown)}")
    PRESETS[preset.name] = preset


def normalise(name: str, prefixes: tuple = ()) -> str:
    """Bone name as compared: no namespace ("ns:"), no preset prefix, lower case, no
    separators."""
    n = name.split(":")[-1].lower()
    for p in prefixes:
        if n.startswith(p.lower()):
            n = n[len(p) :]
            break
    return re.sub(r"[\s_.\-]", "", n)


@dataclass
class Mapping:
    preset: str  # preset name ("" when nothing matched)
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

    @property
    def count(self) -> int:
        return len(self.bones)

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
        if not self.preset:
            return "no known rig"
        text = f"{self.preset}: {self.count} of {len(SMPL_JOINTS)} joints"
        if self.alternatives:
            text += " (also close: " + ", ".join(f"{p} {n}" for p, n in self.alternatives) + ")"
        if self.source == "stored":
            text += " [kept on the armature]"
        return text

    def short_summary(self) -> str:
        """ "Mixamo, 23/24 joints (kept)": the main panel's one line."""
        if not self.preset:
            return "no known rig"
        kept = " (kept)" if self.source == "stored" else ""
        return f"{self.preset}, {self.count}/{len(SMPL_JOINTS)} joints{kept}"

    def missing_note(self) -> str:
        if not self.missing:
            return ""
        return (
            f"not on this rig: {', '.join(self.missing)} (left at rest when reading keys, not "
            "written when writing)"
        )


def _lookup(bone_names, prefixes) -> dict:
    by_key: dict = {}
    for b in bone_names:
        by_key.setdefault(normalise(b, prefixes), b)
    return by_key


def resolve(bone_names, preset: Preset) -> Mapping:
    """The mapping of a preset on a rig with these bones (chains and position bones kept only
    where the rig has them; a bone drives one joint at most)."""
    bone_names = list(bone_names)
    prefixes = preset.prefixes
    by_key = _lookup(bone_names, prefixes)
    m = Mapping(preset.name, {}, source="preset")
    used = set()
    for joint in SMPL_JOINTS:
        for candidate in preset.joints.get(joint, ()):
            b = by_key.get(normalise(candidate, prefixes))
            if b is not None and b not in used:
                m.bones[joint] = b
                used.add(b)
                break
    m.missing = [j for j in SMPL_JOINTS if j not in m.bones]
    for joint, names in (preset.chains or {}).items():
        if joint not in m.bones:
            continue
        found = [by_key[normalise(n, prefixes)] for n in names if normalise(n, prefixes) in by_key]
        found = [b for b in found if b not in used]
        if found:
            m.chains[joint] = found
            used.update(found)
            mode = (preset.chain_modes or {}).get(joint)
            if mode:
                m.chain_modes[joint] = mode
    for joint, name in (preset.positions or {}).items():
        b = by_key.get(normalise(name, prefixes))
        if joint in m.bones and b is not None:
            m.positions[joint] = b
    present = set(bone_names)
    m.settings = {b: dict(v) for b, v in (preset.settings or {}).items() if b in present}
    m.follows = {b: f for b, f in (preset.follows or {}).items() if b in present and f in present}
    root_motion = preset.root_motion
    m.root_motion = root_motion if root_motion in present else ""
    note = preset.note
    if note:
        m.notes.append(f"{preset.name}: {note}")
    return m


def detect(bone_names) -> Mapping:
    """The preset mapping that fits a rig with these bone names best (see the module notes)."""
    bone_names = list(bone_names)
    results = [resolve(bone_names, p) for p in PRESETS.values()]
    results = [m for m in results if m.count > 0]
    if not results:
        return Mapping(
            "",
            {},
            list(SMPL_JOINTS),
            source="auto",
            notes=["no preset matches these bone names; map the joints by hand"],
        )
    top = max(m.count for m in results)
    contenders = [m for m in results if m.count >= top - PRIORITY_MARGIN]
    best = max(contenders, key=lambda m: (PRESETS[m.preset].priority, m.count))
    best.source = "auto"
    best.alternatives = [
        (m.preset, m.count)
        for m in sorted(results, key=lambda m: -m.count)
        if m is not best and m.count >= max(1, best.count // 2)
    ]
    if best.count < top:
        more = ", ".join(f"{p} {n}" for p, n in best.alternatives if n > best.count)
        best.notes.append(
            f"picked {best.preset} ({best.count} joints) over presets mapping more: {more}"
        )
    if best.alternatives:
        best.notes.append(
            "other presets also match: "
            + ", ".join(f"{p} ({n} joints)" for p, n in best.alternatives)
            + "; pick one by name if the guess is wrong"
        )
    if best.missing:
        best.notes.append(best.missing_note())
    return best


def mapping_for(bone_names, preset_name: str = "") -> Mapping:
    """The mapping with a named preset, or auto-detected when `preset_name` is empty or
    "AUTO"; raises ValueError for an unknown preset."""
    if not preset_name or preset_name == "AUTO":
        return detect(bone_names)
    if preset_name not in PRESETS:
        raise ValueError(
            f"unknown rig preset '{preset_name}' (known: {', '.join(sorted(PRESETS))})"
        )
    m = resolve(bone_names, PRESETS[preset_name])
    if m.missing:
        m.notes.append(m.missing_note())
    return m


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
    if d.get("version") != VERSION:
        raise ValueError(
            f"{what}: version {d.get('version')!r} is not supported (expected {VERSION})"
        )
    joints = d.get("joints")
    if not isinstance(joints, dict):
        raise ValueError(f'{what}: "joints" must be an object mapping SMPL joint names to bones')
    names = set(bone_names) if bone_names is not None else None
    m = Mapping(
        str(d.get("preset", "")),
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
        if not entry.get("bone"):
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
        if entry.get("position"):
            m.positions[joint] = bone(entry["position"], f"joints.{joint}.position")
    settings = d.get("settings", {})
    if not isinstance(settings, dict) or not all(isinstance(v, dict) for v in settings.values()):
        raise ValueError(f'{what}: "settings" must map bone names to {{property: value}} objects')
    m.settings = {b: dict(v) for b, v in settings.items() if names is None or b in names}
    follows = d.get("follows", {})
    if not isinstance(follows, dict):
        raise ValueError(f'{what}: "follows" must map bone names to the bone each one copies')
    m.follows = {bone(b, f"follows key '{b}'"): bone(f, f"follows.{b}") for b, f in follows.items()}
    if d.get("root_motion"):  # optional: files written before it existed key the top bone
        m.root_motion = bone(d["root_motion"], "root_motion")
    used = {}
    for joint in SMPL_JOINTS:
        for b in [m.bones.get(joint)] + list(m.chains.get(joint, [])):
            if b is None:
                continue
            if b in used:
                raise ValueError(f"{what}: bone '{b}' is used for both {used[b]} and {joint}")
            used[b] = joint
    m.missing = [j for j in SMPL_JOINTS if j not in m.bones]
    if m.missing:
        m.notes.append(m.missing_note())
    return m


def save_json(path: str, m: Mapping) -> None:
    path = os.path.abspath(path)
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(to_dict(m), f, indent=1)
        f.write("\n")
    os.replace(tmp, path)


def load_json(path: str, bone_names=None) -> Mapping:
    try:
        with open(path, encoding="utf-8") as f:
            d = json.load(f)
    except OSError as e:
        raise ValueError(f"{path}: cannot read ({e.strerror})") from None
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: not JSON ({e.msg} at line {e.lineno})") from None
    return from_dict(d, bone_names, source="file", what=path)
