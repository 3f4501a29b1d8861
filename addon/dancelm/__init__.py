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

# The bpy-free logic (core/) is importable without Blender (tests/python); the rest is the
# Blender side: operators, panels and properties, reading and writing keys.
try:
    import bpy
except ImportError:  # plain Python: only dancelm.core is usable
    bpy = None

if "_modules" in locals():  # reload support (F3 > Reload Scripts): core first, then the glue
    import importlib

    for _m in _modules:  # noqa: F821
        importlib.reload(_m)

from .core import (  # noqa: E402
    body_parts,
    condition_words,
    controls,
    mapping,
    music,
    native_loader,
    params,
    rig_presets,
    rotations,
    text_wrap,
    timeline,
    variation_files,
)

_modules = (
    native_loader,
    mapping,
    rig_presets,
    params,
    rotations,
    timeline,
    controls,
    body_parts,
    condition_words,
    text_wrap,
    variation_files,
    music,
)

if bpy is not None:
    from . import (
        action_compat,
        armature_target,
        job,
        mapping_panel,
        mapping_store,
        models,
        music_io,
        music_panel,
        operators,
        panel,
        param_props,
        preferences,
        preview,
        progress,
        rig_io,
        scene_range,
        smpl_rig,
        text_fit,
        variations,
    )

    _modules += (
        action_compat,
        models,
        mapping_store,
        rig_io,
        text_fit,
        armature_target,
        param_props,
        progress,
        scene_range,
        variations,
        music_io,
        job,
        preferences,
        operators,
        mapping_panel,
        music_panel,
        panel,
        smpl_rig,
        preview,
    )
    _classes = (
        (preferences.DANCELM_AP_preferences,)
        + operators.classes
        + panel.classes
        + mapping_panel.classes
        + music_panel.classes
    )


def register():
    for cls in _classes:
        bpy.utils.register_class(cls)
    panel.register_properties()
    mapping_panel.register_properties()
    music_panel.register_properties()
    progress.register()


def unregister():
    progress.unregister()
    music_panel.unregister_properties()
    mapping_panel.unregister_properties()
    panel.unregister_properties()
    for cls in reversed(_classes):
        bpy.utils.unregister_class(cls)
