"""View3D > Sidebar > DanceLM: the scene's generation settings and the Generate button.

The rig box shows the mapping that generation will use (mapping_panel.draw_mapping); its
tools sit in the "Rig mapping" sub-panel.

The settings live on the scene (scene.dancelm); the button passes them to the operator as
properties, so the panel and scripts go through the same code.
"""
from __future__ import annotations

import bpy

from . import mapping_panel, models, operators, preferences, rig_map
from .job import CONDITION_GROUPS

CONTROLLABLE = ("root",) + rig_map.SMPL_JOINTS


def current_model(context):
    """(model, error message) for the model the operator would use; loads it once."""
    prefs = preferences.get(context)
    path = models.resolve_path("", prefs.model_path if prefs else "")
    model = models.cached(path)
    if model is not None:
        return model, ""
    try:
        return models.load(path), ""
    except models.ModelError as e:
        return None, str(e)
    except ImportError as e:
        return None, str(e)


# Enum items must stay referenced while Blender uses them (a known bpy pitfall).
_items_cache: dict = {}


def _condition_items(group):
    def items(self, context):
        model, _ = current_model(context)
        values = list(model.tokenizer.conditions.get(group, ["none"])) if model else ["none"]
        key = (group, tuple(values))
        if key not in _items_cache:
            _items_cache[key] = [(v, v, f"{group}: {v}") for v in values]
        return _items_cache[key]
    return items


ControlledJoints = type("DANCELM_PG_controlled_joints", (bpy.types.PropertyGroup,), {
    "__annotations__": {j: bpy.props.BoolProperty(name=j, default=False,
                                                  description=f"Drive the generation with the keys of {j}")
                        for j in CONTROLLABLE}})


class DANCELM_PG_settings(bpy.types.PropertyGroup):
    armature: bpy.props.PointerProperty(name="Armature", type=bpy.types.Object,
                                        poll=lambda self, obj: obj.type == "ARMATURE")
    use_scene_range: bpy.props.BoolProperty(name="Scene range as prompt", default=True)
    prompt_start: bpy.props.IntProperty(name="Start", default=1)
    prompt_end: bpy.props.IntProperty(name="End", default=120)
    frames: bpy.props.IntProperty(name="Frames to generate", default=120, min=1, soft_max=3000)
    dancer: bpy.props.EnumProperty(name="Dancer", items=_condition_items("dancer"))
    genre: bpy.props.EnumProperty(name="Genre", items=_condition_items("genre"))
    music: bpy.props.EnumProperty(name="Music", items=_condition_items("music"))
    controlled: bpy.props.PointerProperty(type=ControlledJoints)
    temperature: bpy.props.FloatProperty(name="Temperature", default=1.0, min=0.05, max=3.0)
    top_p: bpy.props.FloatProperty(name="Top-p", default=0.95, min=0.01, max=1.0)
    seed: bpy.props.IntProperty(name="Seed", default=0, min=0)
    variations: bpy.props.IntProperty(name="Variations", default=1, min=1, max=16)
    show_mapping: bpy.props.BoolProperty(name="Show joint map", default=False,
                                         description="Show (and, once kept, edit) the rig mapping per joint")


class DANCELM_PT_panel(bpy.types.Panel):
    bl_label = "DanceLM"
    bl_idname = "DANCELM_PT_panel"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "DanceLM"

    def draw(self, context):
        layout = self.layout
        s = context.scene.dancelm
        layout.prop(s, "armature")
        obj = s.armature

        box = layout.box()
        if obj is None:
            box.label(text="Pick an armature", icon="INFO")
        else:
            mapping_panel.draw_mapping(box, obj, s)

        model, error = current_model(context)
        box = layout.box()
        if model is None:
            box.label(text="Model not loaded", icon="ERROR")
            box.label(text=error[:120])
        else:
            d = models.describe(model)
            box.label(text=f"Model: {d['name']}", icon="ARMATURE_DATA")
            box.label(text=f"{d['parameters'] / 1e6:.2f}M parameters, {d['megabytes']:.1f} MB, {d['fps']:g} fps")

        col = layout.column(align=True)
        col.prop(s, "use_scene_range")
        if not s.use_scene_range:
            row = col.row(align=True)
            row.prop(s, "prompt_start")
            row.prop(s, "prompt_end")
        col.prop(s, "frames")

        col = layout.column(align=True)
        for group in CONDITION_GROUPS:
            col.prop(s, group)

        layout.label(text="Controlled joints (their keys drive the generation):")
        joints = ("root",) + tuple(model.tokenizer.joints) if model else CONTROLLABLE
        grid = layout.grid_flow(columns=2, align=True)
        for j in joints:
            grid.prop(s.controlled, j)

        col = layout.column(align=True)
        col.prop(s, "temperature")
        col.prop(s, "top_p")
        col.prop(s, "seed")
        col.prop(s, "variations")

        status = operators.status
        if status["running"]:
            layout.label(text=f"Generating {status['done']}/{status['total']} frames (ESC cancels)",
                         icon="TIME")
        row = layout.row()
        row.scale_y = 1.5
        row.enabled = obj is not None and model is not None and not status["running"]
        op = row.operator("dancelm.generate_continuation", icon="PLAY")
        if obj is not None:
            op.armature = obj.name
        op.frames = s.frames
        if not s.use_scene_range:
            op.prompt_start = s.prompt_start
            op.prompt_end = s.prompt_end
        op.controlled = ",".join(j for j in joints if getattr(s.controlled, j))
        if model is not None:
            for group in CONDITION_GROUPS:
                setattr(op, group, getattr(s, group))
        op.temperature = s.temperature
        op.top_p = s.top_p
        op.seed = s.seed
        op.variations = s.variations


classes = (ControlledJoints, DANCELM_PG_settings, DANCELM_PT_panel)


def register_properties():
    bpy.types.Scene.dancelm = bpy.props.PointerProperty(type=DANCELM_PG_settings)


def unregister_properties():
    del bpy.types.Scene.dancelm
