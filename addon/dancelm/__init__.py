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

    for _m in (action_compat, rotations, rig_map, rig_io, timeline, models, controls, job, preferences,  # noqa: F821
               condition_words, body_parts, text_fit, armature_target, progress, scene_range,  # noqa: F821
               variations, operators, panel, smpl_rig, preview):  # noqa: F821
        importlib.reload(_m)

import bpy  # noqa: E402

from . import (action_compat, armature_target, body_parts, condition_words, controls, job, models,  # noqa: E402,F401
               operators, panel, preferences, preview, progress, rig_io, rig_map, rotations, scene_range,
               smpl_rig, text_fit, timeline, variations)
from . import mapping_panel, mapping_store, rig_presets  # noqa: E402,F401  (retargeting onto any rig)

_classes = (preferences.DANCELM_AP_preferences,) + operators.classes + panel.classes + mapping_panel.classes


def register():
    for cls in _classes:
        bpy.utils.register_class(cls)
    panel.register_properties()
    mapping_panel.register_properties()
    progress.register()


def unregister():
    progress.unregister()
    mapping_panel.unregister_properties()
    panel.unregister_properties()
    for cls in reversed(_classes):
        bpy.utils.unregister_class(cls)
