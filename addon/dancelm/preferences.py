"""Add-on preferences: another model file, and the sampler's thread count."""
import bpy

from . import models


class DANCELM_AP_preferences(bpy.types.AddonPreferences):
    bl_idname = __package__

    model_path: bpy.props.StringProperty(
        name="Model file", subtype="FILE_PATH", default="",
        description="A dancelm model (.safetensors); empty: the bundled demo model")
    threads: bpy.props.IntProperty(
        name="Threads", default=0, min=0, max=256,
        description="Threads for the native sampler; 0: all cores")

    def draw(self, context):
        layout = self.layout
        layout.prop(self, "model_path")
        layout.label(text=f"Bundled model: {models.BUNDLED_MODEL}")
        layout.prop(self, "threads")


def get(context=None):
    context = context or bpy.context
    addon = context.preferences.addons.get(__package__)
    return addon.preferences if addon is not None else None
