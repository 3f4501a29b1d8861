"""Add-on preferences: another model file, the sampler's thread count, and which frame
range a generation from the panel extends."""

import bpy

from . import models


class DANCELM_AP_preferences(bpy.types.AddonPreferences):
    bl_idname = __package__

    model_path: bpy.props.StringProperty(
        name="Model file",
        subtype="FILE_PATH",
        default="",
        description="A dancelm model (.safetensors); empty: the bundled demo model",
    )
    threads: bpy.props.IntProperty(
        name="Threads",
        default=0,
        min=0,
        max=256,
        description="Threads for the native sampler; 0: all cores",
    )
    extend_range: bpy.props.EnumProperty(
        name="After generating",
        default="SCENE",
        items=[
            (
                "SCENE",
                "Extend the scene's end frame",
                "The scene's end frame moves to the end of the continuation",
            ),
            (
                "PREVIEW",
                "Extend the preview range",
                "The preview range (turned on if off) ends at the end of the continuation; "
                "the scene's own range stays",
            ),
        ],
        description="Which frame range a generation from the panel extends so that playback shows "
        "the continuation (a preview range already in use is always the one extended)",
    )

    def draw(self, context):
        layout = self.layout
        layout.prop(self, "model_path")
        layout.label(text=f"Bundled model: {models.BUNDLED_MODEL}")
        layout.prop(self, "threads")
        layout.prop(self, "extend_range")


def get(context=None):
    context = context or bpy.context
    addon = context.preferences.addons.get(__package__)
    return addon.preferences if addon is not None else None
