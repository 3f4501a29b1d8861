"""A rig mapping (core/mapping) on the Blender side: which one an armature gets, kept on the
armature object (so it survives save and reload), and turned into the native Retarget's
options; the rig settings it needs applied and put back.

Which mapping a rig gets (mapping_for_object): the one stored on the armature when the
animator has kept one (Object.dancelm_rig_map, edited in the sidebar), else the named
preset, else the mapping engine's (mapping.detect, given the bones' hierarchy and rest heads,
so a rig no preset knows is mapped by its structure).
"""

from __future__ import annotations

import json

import numpy as np

from .core.mapping import FORMAT, SMPL_JOINTS, VERSION, Mapping, from_dict, mapping_for


def hierarchy(obj):
    """(bone names, parent indices (-1: none), rest heads (N, 3) in armature space)."""
    bones = list(obj.data.bones)
    names = [b.name for b in bones]
    index = {n: i for i, n in enumerate(names)}
    parents = [index[b.parent.name] if b.parent else -1 for b in bones]
    heads = np.array([tuple(b.head_local) for b in bones], dtype=np.float64).reshape(-1, 3)
    return names, parents, heads


def mapping_for_object(obj, preset_name: str = "") -> Mapping:
    """The mapping the add-on uses for an armature object (see the module notes)."""
    bone_names, parents, heads = hierarchy(obj)
    stored = getattr(obj, "dancelm_rig_map", None)
    if not preset_name and stored is not None and stored.use_stored and len(stored.entries):
        return from_dict(stored_dict(stored), bone_names, source="stored")
    m = mapping_for(bone_names, preset_name, parents, heads)
    if stored is not None:  # the root options of the sidebar hold for detected mappings too
        m.in_place, m.scale_root = stored.in_place, stored.scale_root
    return m


# --- stored on the armature (Object.dancelm_rig_map, see mapping_panel) ---------------------
def store(obj, m: Mapping) -> None:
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
        # After the bone: picking a bone (its update) marks the joint as set by hand.
        e.confidence = float(m.confidence.get(joint, 1.0 if e.bone else 0.0))
        e.reason = m.reasons.get(joint, "")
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
        if e.reason:
            entry["confidence"] = round(float(e.confidence), 3)
            entry["reason"] = e.reason
        joints[e.joint] = entry
    try:
        extra = json.loads(s.settings_json) if s.settings_json else {}
    except json.JSONDecodeError:
        extra = {}
    return {
        "format": FORMAT,
        "version": VERSION,
        "preset": s.preset,
        "in_place": s.in_place,
        "scale_root": s.scale_root,
        "joints": joints,
        "settings": extra.get("settings", {}),
        "follows": extra.get("follows", {}),
        "root_motion": s.root_motion,
    }


# --- hooks used by rig_io.RigIO and job.GenerationJob ----------------------------------------
def retarget_options(mapping, names, obj) -> dict:
    """Keyword options of the native Retarget for this mapping on a rig whose joints are
    `names` (RigIO's order): position bones, chains, rest bone directions, root options."""
    bones = obj.data.bones
    directions = np.array(
        [tuple(bones[n].tail_local - bones[n].head_local) for n in names], dtype=np.float64
    )
    options = {
        "rest_directions": directions,
        "scale_root_by_legs": bool(getattr(mapping, "scale_root", True)),
        "in_place": bool(getattr(mapping, "in_place", False)),
    }
    if getattr(mapping, "positions", None):
        options["position_joints"] = [mapping.positions.get(j, "") for j in SMPL_JOINTS]
    if getattr(mapping, "follows", None):
        options["parent_overrides"] = dict(mapping.follows)
    if getattr(mapping, "chains", None):
        options["chains"] = {j: list(c) for j, c in mapping.chains.items() if c}
        options["chain_modes"] = {j: mapping.chain_modes.get(j, "twist") for j in options["chains"]}
    if options["scale_root_by_legs"]:
        legs = [
            all(j in mapping.bones for j in (f"{s}_hip", f"{s}_knee", f"{s}_ankle"))
            for s in ("left", "right")
        ]
        options["scale_root_by_legs"] = any(legs)  # a rig without legs keeps SMPL's translation
    return options


def keyed_bones(mapping) -> list:
    return (
        mapping.keyed_bones() if hasattr(mapping, "keyed_bones") else list(mapping.bones.values())
    )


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
