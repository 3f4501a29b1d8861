"""DanceLM: a language model of dance in Blender's sidebar (View3D > Sidebar > DanceLM).

Key a few joints or a few seconds of an armature, click "Generate continuation", and get
new actions with the continued dance. The native module (dancelm_native) and the bundled
demo model travel inside the add-on.
"""

bl_info = {
    "name": "DanceLM",
    "author": "dancelm",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "View3D > Sidebar > DanceLM",
    "description": "Continue a dance on your rig with a motion language model",
    "category": "Animation",
}

if "bpy" in locals():  # reload support (F3 > Reload Scripts)
    import importlib

    for _m in (action_compat, rotations, rig_map, rig_io, timeline, models, job, preferences,  # noqa: F821
               operators, panel, smpl_rig, preview):  # noqa: F821
        importlib.reload(_m)

import bpy  # noqa: E402

from . import (action_compat, job, models, operators, panel, preferences, preview, rig_io,  # noqa: E402,F401
               rig_map, rotations, smpl_rig, timeline)
from . import mapping_panel, mapping_store, rig_presets  # noqa: E402,F401  (retargeting onto any rig)

_classes = (preferences.DANCELM_AP_preferences,) + operators.classes + panel.classes + mapping_panel.classes


def register():
    for cls in _classes:
        bpy.utils.register_class(cls)
    panel.register_properties()
    mapping_panel.register_properties()


def unregister():
    mapping_panel.unregister_properties()
    panel.unregister_properties()
    for cls in reversed(_classes):
        bpy.utils.unregister_class(cls)
