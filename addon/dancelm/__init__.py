"""DanceLM: a language model of dance in Blender's sidebar (View3D > Sidebar > DanceLM).

Key a few joints or a few seconds of an armature, click "Generate continuation", and get
new actions with the continued dance. The native module (dancelm_native) and the bundled
demo model travel inside the add-on.
"""

import importlib

bl_info = {
    "name": "DanceLM",
    "author": "dancelm",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "View3D > Sidebar > DanceLM",
    "description": "Continue a dance on your rig with a motion language model",
    "category": "Animation",
}

# Every module of the add-on, once, in the order a reload (F3 > Reload Scripts) follows: each
# after the modules it imports. The bpy-free logic (core/) is importable without Blender
# (tests/python); the rest is the Blender side: operators, panels and properties, reading and
# writing keys.
CORE_MODULES = (
    "core.native_loader",
    "core.output_paths",
    "core.mapping",
    "core.rig_presets",
    "core.params",
    "core.rotations",
    "core.timeline",
    "core.controls",
    "core.body_parts",
    "core.condition_words",
    "core.text_wrap",
    "core.variation_files",
    "core.music",
    "core.contact",
    "core.job_checks",
)
BLENDER_MODULES = (
    "action_compat",
    "models",
    "mapping_store",
    "rig_io",
    "text_fit",
    "armature_target",
    "param_props",
    "progress",
    "scene_range",
    "variations",
    "music_io",
    "job",
    "preferences",
    "music_panel",
    "operators",
    "mapping_panel",
    "panel",
    "smpl_rig",
    "preview",
)

try:
    import bpy
except ImportError:  # plain Python: only dancelm.core is usable
    bpy = None

if "_modules" in locals():  # a reload: the modules again, in the list's order
    for _m in _modules:  # noqa: F821
        importlib.reload(_m)


def _import(names) -> list:
    """The modules, each also a name of the package (dancelm.mapping is dancelm.core.mapping:
    scripts and scenarios reach the core through the add-on's package)."""
    modules = [importlib.import_module("." + name, __name__) for name in names]
    globals().update({name.rpartition(".")[2]: m for name, m in zip(names, modules)})
    return modules


_modules = _import(CORE_MODULES)

if bpy is not None:
    _modules += _import(BLENDER_MODULES)

    # What register() and unregister() use.
    from . import mapping_panel, music_panel, operators, panel, preferences, progress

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
