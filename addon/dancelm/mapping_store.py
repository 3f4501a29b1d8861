"""The full rig mapping (bones, chains, position bones, rig settings, root options): found
from the presets, stored on the armature object (so it survives save and reload), saved to
and loaded from JSON, and turned into the native Retarget's options.

Which mapping a rig gets (mapping_for_object): the one stored on the armature when the
animator has kept one (Object.dancelm_rig_map, edited in the sidebar), else the named
preset, else auto-detection. Auto-detection (detect) takes the preset mapping the most
joints, except that a preset with a higher priority wins among those within a few joints of
the best (a generated Rigify rig maps fully as a DEF- skeleton too, but only its FK
controls can be keyed); the others that came close are reported, never silently dropped.
"""
from __future__ import annotations

import json
import os
from dataclasses import dataclass, field

import numpy as np

from .core import rig_presets  # noqa: F401  (rig_presets registers the presets)
from .core.mapping import PRESETS, SMPL_JOINTS, RigMapping, map_with_preset, normalise

FORMAT = "dancelm-rig-map"
VERSION = 1
CHAIN_MODES = ("twist", "bend")
# Presets within this many joints of the best one compete by priority.
PRIORITY_MARGIN = 3


@dataclass
class FullMapping(RigMapping):
    chains: dict = field(default_factory=dict)       # SMPL joint -> [bone, ...] after the driving bone
    chain_modes: dict = field(default_factory=dict)  # SMPL joint -> "twist" | "bend"
    positions: dict = field(default_factory=dict)    # SMPL joint -> bone marking its place
    settings: dict = field(default_factory=dict)     # bone -> {custom property: value}
    follows: dict = field(default_factory=dict)      # bone -> bone whose transform it copies
    root_motion: str = ""                            # bone keyed with the root translation ("": top bone)
    in_place: bool = False
    scale_root: bool = True
    source: str = "auto"                             # "auto", "preset", "stored", "file"
    notes: list = field(default_factory=list)

    def keyed_bones(self) -> list:
        """Bones that receive rotation keys: the driving bones and their chains."""
        out = list(self.bones.values())
        for joint in SMPL_JOINTS:
            out.extend(self.chains.get(joint, ()))
        return out

    def summary(self) -> str:
        text = super().summary()
        if self.source == "stored":
            text += " [kept on the armature]"
        return text

    def short_summary(self) -> str:
        """"Mixamo, 23/24 joints (kept)": the main panel's one line."""
        if not self.preset:
            return "no known rig"
        return f"{self.preset}, {self.count}/{len(SMPL_JOINTS)} joints" + (" (kept)" if self.source == "stored" else "")

    def missing_note(self) -> str:
        if not self.missing:
            return ""
        return (f"not on this rig: {', '.join(self.missing)} (left at rest when reading keys, not written "
                "when writing)")


def _lookup(bone_names, prefixes) -> dict:
    by_key: dict = {}
    for b in bone_names:
        by_key.setdefault(normalise(b, prefixes), b)
    return by_key


def resolve(bone_names, preset) -> FullMapping:
    """The full mapping of a preset on a rig with these bones (chains and position bones
    kept only where the rig has them)."""
    bone_names = list(bone_names)
    base = map_with_preset(bone_names, preset)
    m = FullMapping(preset.name, base.bones, base.missing, source="preset")
    prefixes = preset.prefixes
    by_key = _lookup(bone_names, prefixes)
    used = set(m.bones.values())
    for joint, names in (getattr(preset, "chains", None) or {}).items():
        if joint not in m.bones:
            continue
        found = [by_key[normalise(n, prefixes)] for n in names if normalise(n, prefixes) in by_key]
        found = [b for b in found if b not in used]
        if found:
            m.chains[joint] = found
            used.update(found)
            mode = (getattr(preset, "chain_modes", None) or {}).get(joint)
            if mode:
                m.chain_modes[joint] = mode
    for joint, name in (getattr(preset, "positions", None) or {}).items():
        b = by_key.get(normalise(name, prefixes))
        if joint in m.bones and b is not None:
            m.positions[joint] = b
    present = set(bone_names)
    m.settings = {b: dict(v) for b, v in (getattr(preset, "settings", None) or {}).items() if b in present}
    m.follows = {b: f for b, f in (getattr(preset, "follows", None) or {}).items() if b in present and f in present}
    root_motion = getattr(preset, "root_motion", "") or ""
    m.root_motion = root_motion if root_motion in present else ""
    note = getattr(preset, "note", "")
    if note:
        m.notes.append(f"{preset.name}: {note}")
    return m


def detect(bone_names) -> FullMapping:
    bone_names = list(bone_names)
    results = [resolve(bone_names, p) for p in PRESETS.values()]
    results = [m for m in results if m.count > 0]
    if not results:
        return FullMapping("", {}, list(SMPL_JOINTS), source="auto",
                           notes=["no preset matches these bone names; map the joints by hand"])
    top = max(m.count for m in results)
    contenders = [m for m in results if m.count >= top - PRIORITY_MARGIN]
    best = max(contenders, key=lambda m: (getattr(PRESETS[m.preset], "priority", 0), m.count))
    best.source = "auto"
    best.alternatives = [(m.preset, m.count) for m in sorted(results, key=lambda m: -m.count)
                         if m is not best and m.count >= max(1, best.count // 2)]
    if best.count < top:
        best.notes.append(f"picked {best.preset} ({best.count} joints) over presets mapping more: " +
                          ", ".join(f"{p} {n}" for p, n in best.alternatives if n > best.count))
    if best.alternatives:
        best.notes.append("other presets also match: " + ", ".join(f"{p} ({n} joints)" for p, n in best.alternatives) +
                          "; pick one by name if the guess is wrong")
    if best.missing:
        best.notes.append(best.missing_note())
    return best


def mapping_for_object(obj, preset_name: str = "") -> FullMapping:
    """The mapping the add-on uses for an armature object (see the module notes)."""
    bone_names = [b.name for b in obj.data.bones]
    stored = getattr(obj, "dancelm_rig_map", None)
    if not preset_name and stored is not None and stored.use_stored and len(stored.entries):
        return from_dict(stored_dict(stored), bone_names, source="stored")
    if not preset_name or preset_name == "AUTO":
        m = detect(bone_names)
    elif preset_name not in PRESETS:
        raise ValueError(f"unknown rig preset '{preset_name}' (known: {', '.join(sorted(PRESETS))})")
    else:
        m = resolve(bone_names, PRESETS[preset_name])
        if m.missing:
            m.notes.append(m.missing_note())
    if stored is not None:  # the root options of the sidebar hold for detected mappings too
        m.in_place, m.scale_root = stored.in_place, stored.scale_root
    return m


# --- JSON form ---------------------------------------------------------------------------
def to_dict(m: FullMapping) -> dict:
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
    return {"format": FORMAT, "version": VERSION, "preset": m.preset, "in_place": bool(m.in_place),
            "scale_root": bool(m.scale_root), "joints": joints, "settings": m.settings, "follows": m.follows,
            "root_motion": m.root_motion}


def from_dict(d: dict, bone_names=None, source: str = "file", what: str = "rig map") -> FullMapping:
    """A mapping from its JSON form; with `bone_names`, every bone must exist on the rig.
    Raises ValueError naming the field that is wrong."""
    if not isinstance(d, dict) or d.get("format") != FORMAT:
        raise ValueError(f"{what}: not a DanceLM rig map (expected \"format\": \"{FORMAT}\")")
    if d.get("version") != VERSION:
        raise ValueError(f"{what}: version {d.get('version')!r} is not supported (expected {VERSION})")
    joints = d.get("joints")
    if not isinstance(joints, dict):
        raise ValueError(f"{what}: \"joints\" must be an object mapping SMPL joint names to bones")
    names = set(bone_names) if bone_names is not None else None
    m = FullMapping(str(d.get("preset", "")), {}, [], source=source, in_place=bool(d.get("in_place", False)),
                    scale_root=bool(d.get("scale_root", True)))

    def bone(value, field_name):
        if not isinstance(value, str) or not value:
            raise ValueError(f"{what}: {field_name} must be a bone name")
        if names is not None and value not in names:
            raise ValueError(f"{what}: {field_name} is '{value}', which the armature does not have")
        return value

    for joint, entry in joints.items():
        if joint not in SMPL_JOINTS:
            raise ValueError(f"{what}: '{joint}' is not an SMPL joint (expected one of {', '.join(SMPL_JOINTS)})")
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
                raise ValueError(f"{what}: joints.{joint}.chain_mode is '{mode}', expected one of {CHAIN_MODES}")
            m.chain_modes[joint] = mode
        if entry.get("position"):
            m.positions[joint] = bone(entry["position"], f"joints.{joint}.position")
    settings = d.get("settings", {})
    if not isinstance(settings, dict) or not all(isinstance(v, dict) for v in settings.values()):
        raise ValueError(f"{what}: \"settings\" must map bone names to {{property: value}} objects")
    m.settings = {b: dict(v) for b, v in settings.items() if names is None or b in names}
    follows = d.get("follows", {})
    if not isinstance(follows, dict):
        raise ValueError(f"{what}: \"follows\" must map bone names to the bone each one copies")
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


def save_json(path: str, m: FullMapping) -> None:
    path = os.path.abspath(path)
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(to_dict(m), f, indent=1)
        f.write("\n")
    os.replace(tmp, path)


def load_json(path: str, bone_names=None) -> FullMapping:
    try:
        with open(path, encoding="utf-8") as f:
            d = json.load(f)
    except OSError as e:
        raise ValueError(f"{path}: cannot read ({e.strerror})") from None
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: not JSON ({e.msg} at line {e.lineno})") from None
    return from_dict(d, bone_names, source="file", what=path)


# --- stored on the armature (Object.dancelm_rig_map, see mapping_panel) ---------------------
def store(obj, m: FullMapping) -> None:
    """Keeps `m` on the armature object (saved with the .blend file) and makes it the one used."""
    s = obj.dancelm_rig_map
    s.entries.clear()
    for joint in SMPL_JOINTS:
        e = s.entries.add()
        e.joint = joint
        e.bone = m.bones.get(joint, "")
        e.position = m.positions.get(joint, "")
        e.chain = ", ".join(m.chains.get(joint, []))
        e.chain_mode = m.chain_modes.get(joint, "twist")
    s.preset = m.preset
    s.in_place = m.in_place
    s.scale_root = m.scale_root
    s.settings_json = json.dumps({"settings": m.settings, "follows": m.follows})
    s.root_motion = m.root_motion
    s.use_stored = True


def stored_dict(s) -> dict:
    joints = {}
    for e in s.entries:
        if not e.bone:
            continue
        entry = {"bone": e.bone}
        chain = [b.strip() for b in e.chain.split(",") if b.strip()]
        if chain:
            entry["chain"] = chain
            entry["chain_mode"] = e.chain_mode
        if e.position:
            entry["position"] = e.position
        joints[e.joint] = entry
    try:
        extra = json.loads(s.settings_json) if s.settings_json else {}
    except json.JSONDecodeError:
        extra = {}
    return {"format": FORMAT, "version": VERSION, "preset": s.preset, "in_place": s.in_place,
            "scale_root": s.scale_root, "joints": joints, "settings": extra.get("settings", {}),
            "follows": extra.get("follows", {}), "root_motion": s.root_motion}


# --- hooks used by rig_io.RigIO and job.GenerationJob ----------------------------------------
def retarget_options(mapping, names, obj) -> dict:
    """Keyword options of the native Retarget for this mapping on a rig whose joints are
    `names` (RigIO's order): position bones, chains, rest bone directions, root options."""
    bones = obj.data.bones
    directions = np.array([tuple(bones[n].tail_local - bones[n].head_local) for n in names], dtype=np.float64)
    options = {"rest_directions": directions, "scale_root_by_legs": bool(getattr(mapping, "scale_root", True)),
               "in_place": bool(getattr(mapping, "in_place", False))}
    if getattr(mapping, "positions", None):
        options["position_joints"] = [mapping.positions.get(j, "") for j in SMPL_JOINTS]
    if getattr(mapping, "follows", None):
        options["parent_overrides"] = dict(mapping.follows)
    if getattr(mapping, "chains", None):
        options["chains"] = {j: list(c) for j, c in mapping.chains.items() if c}
        options["chain_modes"] = {j: mapping.chain_modes.get(j, "twist") for j in options["chains"]}
    if options["scale_root_by_legs"]:
        legs = [all(j in mapping.bones for j in (f"{s}_hip", f"{s}_knee", f"{s}_ankle")) for s in ("left", "right")]
        options["scale_root_by_legs"] = any(legs)  # a rig without legs keeps SMPL's translation
    return options


def keyed_bones(mapping) -> list:
    return mapping.keyed_bones() if hasattr(mapping, "keyed_bones") else list(mapping.bones.values())


def apply_rig_settings(obj, mapping) -> list:
    """Sets the custom properties the mapping needs (a generated Rigify rig's limbs to FK);
    returns 'bone[prop] = value' for each one changed. GenerationJob.apply calls it only
    once the results are written, so a failed or cancelled run leaves the rig as it was."""
    changed = []
    for bone, props in getattr(mapping, "settings", {}).items():
        pb = obj.pose.bones.get(bone)
        if pb is None:
            continue
        for prop, value in props.items():
            if prop in pb.keys() and pb[prop] != value:
                pb[prop] = type(pb[prop])(value)
                changed.append(f"{bone}[{prop}] = {value}")
    return changed


def rig_settings_snapshot(obj, mapping) -> list:
    """(bone, property, value) of every custom property apply_rig_settings may change, as
    they are now (for restore_rig_settings)."""
    out = []
    for bone, props in getattr(mapping, "settings", {}).items():
        pb = obj.pose.bones.get(bone)
        if pb is None:
            continue
        out.extend((bone, prop, pb[prop]) for prop in props if prop in pb.keys())
    return out


def restore_rig_settings(obj, snapshot) -> None:
    for bone, prop, value in snapshot:
        pb = obj.pose.bones.get(bone)
        if pb is not None and prop in pb.keys() and pb[prop] != value:
            pb[prop] = value
