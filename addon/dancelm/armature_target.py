"""Which armature the DanceLM panel works on: the active one (or the armature of the active
character mesh), following the selection, unless the animator pins one.

Scene settings (panel.DANCELM_PG_settings): `armature` (the pinned one) and `pin_armature`.
Picking an armature in the panel's field pins it; pinning with the pin button pins the one
shown.
"""

from __future__ import annotations


def followed_armature(context):
    """The active object if it is an armature; for a mesh, the armature it is parented to or
    deformed by; with nothing of that active, the scene's only armature (if it has one)."""
    obj = getattr(context, "active_object", None)
    if obj is not None:
        if obj.type == "ARMATURE":
            return obj
        if obj.parent is not None and obj.parent.type == "ARMATURE":
            return obj.parent
        for mod in getattr(obj, "modifiers", ()):
            if mod.type == "ARMATURE" and mod.object is not None:
                return mod.object
    scene = getattr(context, "scene", None)
    armatures = [o for o in scene.objects if o.type == "ARMATURE"] if scene is not None else []
    return armatures[0] if len(armatures) == 1 else None


def panel_armature(context):
    """The armature the panel shows and generation runs on."""
    settings = getattr(context.scene, "dancelm", None)
    if settings is not None and settings.pin_armature and settings.armature is not None:
        return settings.armature
    return followed_armature(context)


_picking = False  # on_armature_picked is pinning: on_pin keeps the picked armature


def on_armature_picked(settings, context):
    """Update of `armature`: an armature picked in the field (or set from a script) stays
    (pinned)."""
    global _picking
    if settings.armature is not None and not settings.pin_armature:
        _picking = True
        try:
            settings.pin_armature = True
        finally:
            _picking = False


def on_pin(settings, context):
    """Update of `pin_armature`: the pin button keeps the armature shown now."""
    if settings.pin_armature and not _picking:
        shown = followed_armature(context)
        if shown is not None and shown != settings.armature:
            settings.armature = shown
