"""View3D > Sidebar > DanceLM: the scene's generation settings and the Generate button.

The panel follows the active armature (armature_target; the pin keeps one), shows the rig
mapping and the model in one line each (details in the "Rig mapping" and "Model"
sub-panels), the prompt range, the conditioning values in words (condition_words), control
by body part under the rig's own bone names (body_parts), and the Generate button, or,
while a run goes, its progress with a Cancel button (progress). The "Variations" sub-panel
lists the last run's actions (variations). Every label fits the sidebar's default width:
long ones are wrapped (text_fit), and tests/blender measures each one.

The settings live on the scene (scene.dancelm); the button passes them to the operator as
properties, so the panel and scripts go through the same code.
"""

from __future__ import annotations

import bpy

from . import (
    armature_target,
    mapping_panel,
    mapping_store,
    models,
    music_panel,
    param_props,
    preferences,
    progress,
    text_fit,
    variations,
)
from .core import body_parts, condition_words, mapping, params
from .core.native_loader import native
from .job import CONDITION_GROUPS
from .rig_io import RigError, RigIO

CONTROLLABLE = ("root",) + mapping.SMPL_JOINTS
GROUP_TITLES = {g: g.capitalize() for g in CONDITION_GROUPS}  # "Dancer", "Genre", ...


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


def controllable(model) -> list:
    """Joints the model can control: "root" and its tokenizer's joints."""
    return ["root"] + list(model.tokenizer.joints) if model is not None else list(CONTROLLABLE)


def _cached_controllable() -> list:
    """controllable() of the loaded model without loading one (property getters run often)."""
    prefs = preferences.get(bpy.context)
    return controllable(models.cached(models.resolve_path("", prefs.model_path if prefs else "")))


# Enum items must stay referenced while Blender uses them (a known bpy pitfall).
_items_cache: dict = {}


def _condition_items(group):
    def items(self, context):
        model, _ = current_model(context)
        values = list(model.tokenizer.conditions.get(group, ["none"])) if model else ["none"]
        labels = models.condition_labels(model) if model else {}
        words = condition_words.items(group, values, labels)
        key = (group, tuple(map(tuple, words)))
        if key not in _items_cache:
            _items_cache[key] = words
        return _items_cache[key]

    return items


def _group_getter(group):
    def get(self):
        joints = body_parts.members(group, _cached_controllable())
        return bool(joints) and all(getattr(self, j) for j in joints)

    return get


def _group_setter(group):
    def set_(self, value):
        for j in body_parts.members(group, _cached_controllable()):
            setattr(self, j, bool(value))

    return set_


ControlledJoints = type(
    "DANCELM_PG_controlled_joints",
    (bpy.types.PropertyGroup,),
    {
        "__annotations__": {
            **{
                j: bpy.props.BoolProperty(
                    name=j,
                    default=False,
                    description=(
                        f"SMPL {j}: drive the generation with this bone's keys"
                        if j != "root"
                        else "SMPL root: drive the whole body's path (translation and turning) "
                        "with the keys of the root motion bone"
                    ),
                )
                for j in CONTROLLABLE
            },
            **{
                f"group_{g.id}": bpy.props.BoolProperty(
                    name=g.label,
                    description=f"{g.description}: their keys drive the generation",
                    get=_group_getter(g),
                    set=_group_setter(g),
                )
                for g in body_parts.GROUPS
            },
        }
    },
)

GroupsShown = {
    f"show_{g.id}": bpy.props.BoolProperty(
        name=f"Show {g.label.lower()}",
        default=False,
        description=f"Show the joints of the {g.label.lower()}",
    )
    for g in body_parts.GROUPS
}


# Conditioning values: one list per group the native tokenizer knows (dancer, genre, ...).
ConditionLists = {
    g: bpy.props.EnumProperty(name=GROUP_TITLES[g], items=_condition_items(g))
    for g in CONDITION_GROUPS
}


class DANCELM_PG_settings(bpy.types.PropertyGroup):
    # The generation parameters come from core/params (the operator's are made from it too).
    __annotations__ = {**GroupsShown, **ConditionLists, **param_props.annotations(hard_limits=True)}
    armature: bpy.props.PointerProperty(
        name="Armature",
        type=bpy.types.Object,
        poll=lambda self, obj: obj.type == "ARMATURE",
        update=armature_target.on_armature_picked,
        description="The armature to generate for (picking one pins it)",
    )
    guidance_from_model: bpy.props.BoolProperty(
        name="Model's guidance",
        default=True,
        description="Use the guidance scale the model file recommends; off: the slider's",
    )
    pin_armature: bpy.props.BoolProperty(
        name="Pin armature",
        default=False,
        update=armature_target.on_pin,
        description="Keep this armature; unpinned, the panel follows the active armature",
    )
    use_scene_range: bpy.props.BoolProperty(
        name="Scene range as prompt",
        default=True,
        description="The prompt is the scene's frame range",
    )
    prompt_start: bpy.props.IntProperty(name="Start", default=1)
    prompt_end: bpy.props.IntProperty(name="End", default=120)
    controlled: bpy.props.PointerProperty(type=ControlledJoints)
    show_mapping: bpy.props.BoolProperty(
        name="Show joint map",
        default=False,
        description="Show (and, once kept, edit) the rig mapping per joint",
    )
    results: bpy.props.CollectionProperty(type=variations.DANCELM_PG_variation)
    results_armature: bpy.props.PointerProperty(
        name="Armature of the last run", type=bpy.types.Object
    )


def prompt_end(scene) -> int:
    s = scene.dancelm
    return scene.frame_end if s.use_scene_range else s.prompt_end


def _mapping(obj):
    try:
        return mapping_store.mapping_for_object(obj)
    except ValueError:
        return None


def draw_armature(layout, context, s, obj) -> None:
    row = layout.row(align=True)
    if s.pin_armature:
        row.prop(s, "armature", text="")
    elif obj is not None:
        row.label(text=obj.name, icon="ARMATURE_DATA")
    else:
        row.label(text="Select an armature", icon="INFO")
    row.prop(s, "pin_armature", text="", icon="PINNED" if s.pin_armature else "UNPINNED")


def draw_body_parts(layout, s, model, mapping) -> None:
    layout.label(text="Control by body part")
    row = layout.row(align=True)
    row.operator(
        "dancelm.control_keyed_bones", text="Keyed bones"
    )  # two halves of the row: no icons
    row.operator("dancelm.control_none", text="None")
    col = layout.column(align=True)
    joints = controllable(model)
    for group in body_parts.GROUPS:
        members = body_parts.members(group, joints)
        if not members:
            continue
        shown = getattr(s, f"show_{group.id}")
        row = col.row(align=True)
        row.prop(
            s,
            f"show_{group.id}",
            text="",
            emboss=False,
            icon="TRIA_DOWN" if shown else "TRIA_RIGHT",
        )
        on = sum(bool(getattr(s.controlled, j)) for j in members)
        partly = f" ({on}/{len(members)})" if 0 < on < len(members) else ""
        row.prop(s.controlled, f"group_{group.id}", text=group.label + partly)
        if shown:
            for joint in members:
                r = col.row(align=True)
                r.label(text="", icon="BLANK1")
                r.prop(s.controlled, joint, text=body_parts.display_name(joint, mapping))


class DANCELM_PT_panel(bpy.types.Panel):
    bl_label = "DanceLM"
    bl_idname = "DANCELM_PT_panel"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "DanceLM"

    def draw(self, context):
        layout = self.layout
        s = context.scene.dancelm
        obj = armature_target.panel_armature(context)
        draw_armature(layout, context, s, obj)
        mapping = _mapping(obj) if obj is not None else None
        if obj is not None:
            mapping_panel.draw_summary(layout, context, obj)

        model, error = current_model(context)
        if model is None:
            text_fit.wrapped_label(layout, context, f"Model not loaded: {error}", icon="ERROR")
        else:
            d = models.describe(model)
            text_fit.wrapped_label(layout, context, f"Model: {d['name']}")

        col = layout.column(align=True)
        col.prop(s, "use_scene_range")
        if not s.use_scene_range:
            row = col.row(align=True)
            row.prop(s, "prompt_start")
            row.prop(s, "prompt_end")
        col.prop(s, "frames")

        col = layout.column(align=True)
        for group in CONDITION_GROUPS:
            col.label(text=GROUP_TITLES[group])
            col.prop(s, group, text="")
        if model is not None:  # values the training data never combines: said, not refused
            chosen = {g: getattr(s, g) for g in CONDITION_GROUPS}
            vocabulary = {g: list(v) for g, v in model.tokenizer.conditions.items()}
            labels = models.condition_labels(model)
            for warning in condition_words.combination_warnings(labels, vocabulary, chosen):
                text_fit.wrapped_label(col, context, warning, icon="INFO")

        draw_body_parts(layout, s, model, mapping)
        layout.prop(s, "variations")

        if progress.state["running"]:
            progress.draw(layout, context)
            return
        row = layout.row()
        row.scale_y = 1.5
        row.enabled = obj is not None and model is not None
        op = row.operator("dancelm.generate_from_panel", icon="PLAY")
        if obj is not None:
            op.armature = obj.name
        if not s.use_scene_range:
            op.prompt_start = s.prompt_start
            op.prompt_end = s.prompt_end
        joints = controllable(model)
        op.controlled = ",".join(j for j in joints if getattr(s.controlled, j))
        if model is not None:
            for group in CONDITION_GROUPS:
                setattr(op, group, getattr(s, group))
        for param in params.PARAMS:
            if param.name == "guidance" and s.guidance_from_model:
                continue  # left unset: the operator uses the model file's recommended scale
            setattr(op, param.name, getattr(s, param.name))
        music_panel.to_operator(op, context.scene)  # the Music box's settings


class _SubPanel:
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "DanceLM"
    bl_parent_id = "DANCELM_PT_panel"


class DANCELM_PT_variations(_SubPanel, bpy.types.Panel):
    """The last run's variations, one click to put each on the armature."""

    bl_label = "Variations"
    bl_idname = "DANCELM_PT_variations"
    bl_order = 0

    @classmethod
    def poll(cls, context):
        return bool(variations.listed(context.scene.dancelm))

    def draw(self, context):
        variations.draw(self.layout, context.scene.dancelm)


class DANCELM_PT_sampling(_SubPanel, bpy.types.Panel):
    bl_label = "Sampling"
    bl_idname = "DANCELM_PT_sampling"
    bl_order = 2
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        s = context.scene.dancelm
        col = self.layout.column(align=True)
        for name in ("temperature", "top_k", "top_p"):
            col.prop(s, name)
        col.prop(s, "guidance_from_model")
        row = col.row(align=True)
        row.active = not s.guidance_from_model  # shown, but the model's scale is used
        row.prop(s, "guidance")
        col.prop(s, "seed")
        self.layout.prop(s, "feet_on_floor")


class DANCELM_PT_model(_SubPanel, bpy.types.Panel):
    """What the loaded model is: file, size, frame rate, window, training."""

    bl_label = "Model"
    bl_idname = "DANCELM_PT_model"
    bl_order = 3
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        model, error = current_model(context)
        if model is None:
            text_fit.wrapped_label(layout, context, error, icon="ERROR")
            return
        d = models.describe(model)
        col = layout.column(align=True)
        text_fit.wrapped_label(col, context, d["name"])
        col.label(text=f"{d['parameters'] / 1e6:.2f}M parameters")
        col.label(text=f"{d['megabytes']:.1f} MB, {d['fps']:g} fps")
        col.label(text=f"Window: {model.window_frames} frames")
        steps = d["provenance"].get("steps")
        if steps is not None:
            col.label(text=f"Trained for {steps} steps" if steps else "Untrained (random weights)")
        labelled = sum(len(v) for v in d["labels"].values())
        col.label(text=f"{labelled} named values" if labelled else "Values by their raw names")
        if d["credits"]:  # what the data's licences ask of anyone showing the model's output
            box = layout.box()
            box.label(text="Trained on", icon="INFO")
            for credit in d["credits"]:
                text_fit.wrapped_label(box, context, credit)


# --- control presets -------------------------------------------------------------------
class DANCELM_OT_control_keyed_bones(bpy.types.Operator):
    bl_idname = "dancelm.control_keyed_bones"
    bl_label = "Keyed bones"
    # The tooltip: Blender's default for it, the docstring, would not fit in 100 columns.
    bl_description = (
        "Control exactly the joints whose bones carry keys over the generated range "
        "(after the prompt's last frame)"
    )
    bl_options = {"REGISTER", "UNDO"}

    armature: bpy.props.StringProperty(
        name="Armature", description="Armature object (default: the panel's)"
    )

    def execute(self, context):
        obj = (
            bpy.data.objects.get(self.armature)
            if self.armature
            else armature_target.panel_armature(context)
        )
        if obj is None or obj.type != "ARMATURE":
            self.report({"ERROR"}, "no armature to read keys from (select one)")
            return {"CANCELLED"}
        action = obj.animation_data.action if obj.animation_data is not None else None
        if action is None:
            self.report({"ERROR"}, f"armature '{obj.name}' has no action: key it first")
            return {"CANCELLED"}
        try:
            native()
            mapping = mapping_store.mapping_for_object(obj)
            rig = RigIO(obj, mapping)
        except (ValueError, RigError, ImportError) as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        model, _ = current_model(context)
        after = prompt_end(context.scene)
        joints = controllable(model)
        keyed = body_parts.keyed_joints(
            joints,
            mapping,
            rig.keyed_bones(action),
            rig.keyed_locations(action),
            after,
            rig.root_bones,
        )
        controlled = context.scene.dancelm.controlled
        for joint in joints:
            setattr(controlled, joint, joint in keyed)
        if keyed:
            self.report({"INFO"}, f"controlling {len(keyed)} keyed joint(s): {', '.join(keyed)}")
        else:
            self.report({"WARNING"}, f"no bone of '{obj.name}' has keys after frame {after}")
        return {"FINISHED"}


class DANCELM_OT_control_none(bpy.types.Operator):
    """Control no joint: the model generates every one"""

    bl_idname = "dancelm.control_none"
    bl_label = "None"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        controlled = context.scene.dancelm.controlled
        for joint in CONTROLLABLE:
            setattr(controlled, joint, False)
        return {"FINISHED"}


classes = (
    ControlledJoints,
    variations.DANCELM_PG_variation,
    DANCELM_PG_settings,
    DANCELM_PT_panel,
    DANCELM_PT_variations,
    DANCELM_PT_sampling,
    DANCELM_PT_model,
    DANCELM_OT_control_keyed_bones,
    DANCELM_OT_control_none,
    variations.DANCELM_OT_use_variation,
    variations.DANCELM_OT_delete_other_variations,
)


def register_properties():
    bpy.types.Scene.dancelm = bpy.props.PointerProperty(type=DANCELM_PG_settings)


def unregister_properties():
    del bpy.types.Scene.dancelm
