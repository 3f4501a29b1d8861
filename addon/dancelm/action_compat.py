"""Action access across Blender versions, in one place.

Blender 3.x-4.3 keep an action's F-curves in ``action.fcurves``. Blender 4.4 introduced
slotted actions (``action.slots``, ``action.layers[].strips[].channelbag(slot)``), and 5.0
removed ``action.fcurves``. Every other module reaches F-curves through ``action_fcurves``
and assigns actions through ``assign_action``, so the rest of the add-on is version-free.
"""

from __future__ import annotations

import bpy

SLOTTED = bpy.app.version >= (4, 4, 0)


def _object_slot(action, owner, ensure: bool):
    """The slot of `action` that animates the object `owner`."""
    ad = getattr(owner, "animation_data", None) if owner is not None else None
    if ad is not None and ad.action == action and ad.action_slot is not None:
        return ad.action_slot
    for slot in action.slots:
        if slot.target_id_type in {"OBJECT", "UNSPECIFIED"}:
            return slot
    if not ensure:
        return None
    return action.slots.new(id_type="OBJECT", name=owner.name if owner is not None else "Object")


def action_fcurves(action, owner=None, ensure: bool = False):
    """The F-curve collection of `action` that animates `owner` (an Object), or None when
    the action holds none for it and `ensure` is False. With `ensure`, the slot, layer,
    keyframe strip and channelbag are created as needed (Blender 4.4+)."""
    if not SLOTTED:
        return action.fcurves
    slot = _object_slot(action, owner, ensure)
    if slot is None:
        return None
    if ensure and len(action.layers) == 0:
        action.layers.new("Layer").strips.new(type="KEYFRAME")
    for layer in action.layers:
        for strip in layer.strips:
            bag = strip.channelbag(slot, ensure=False)
            if bag is not None:
                return bag.fcurves
    if not ensure:
        return None
    return action.layers[0].strips[0].channelbag(slot, ensure=True).fcurves


def new_fcurve(fcurves, data_path: str, index: int, group: str):
    """A new F-curve in a collection returned by action_fcurves."""
    if SLOTTED:
        return fcurves.new(data_path, index=index, group_name=group)
    return fcurves.new(data_path, index=index, action_group=group)


def assign_action(owner, action) -> None:
    """Makes `action` the active action of `owner`, on its object slot (4.4+)."""
    if owner.animation_data is None:
        owner.animation_data_create()
    owner.animation_data.action = action
    if SLOTTED and action is not None and owner.animation_data.action_slot is None:
        slot = _object_slot(action, owner, ensure=False)
        if slot is not None:
            owner.animation_data.action_slot = slot
