"""The armature's joint map in the sidebar: kept on the armature object
(Object.dancelm_rig_map, saved with the .blend file), saved to and loaded from JSON, with
the root options (scale by leg length, in place).

The main DanceLM panel shows one line (draw_summary: preset and joint count); the "Rig
mapping" sub-panel shows the rest (draw_mapping: the whole summary, the notes, the joint
map, editable once kept) and the tools: preset, keep/forget, save/load, root options.
Until the animator keeps a mapping ("Keep on armature"), the auto-detected one is shown and
used; once kept, the per-joint fields are what the add-on uses (mapping_store).
"""

from __future__ import annotations

import bpy
from bpy_extras.io_utils import ExportHelper, ImportHelper

from . import armature_target, mapping_store, text_fit
from .core import mapping
from .core.mapping import PRESETS, SMPL_JOINTS


def _preset_items(self, context):
    items = [("AUTO", "Auto-detect", "Pick the preset that maps the most joints")]
    items += [(name, name, p.description) for name, p in PRESETS.items()]
    _preset_items.cache = items  # enum items must stay referenced
    return items


def _bone_picked(entry, _context):
    """A bone picked in the sidebar is the animator's: full confidence, said so."""
    entry.confidence = 1.0 if entry.bone else 0.0
    entry.reason = "picked by the animator" if entry.bone else ""


class DANCELM_PG_joint_entry(bpy.types.PropertyGroup):
    joint: bpy.props.StringProperty(name="SMPL joint")
    bone: bpy.props.StringProperty(
        name="Bone",
        description="Bone driven by this SMPL joint ('' : not on this rig)",
        update=_bone_picked,
    )
    confidence: bpy.props.FloatProperty(
        name="Confidence", min=0.0, max=1.0, description="How sure the mapping engine is"
    )
    reason: bpy.props.StringProperty(name="Reason", description="Why this bone was chosen")
    position: bpy.props.StringProperty(
        name="Place",
        description="Bone whose head marks the joint's place, when the keyed bone is a control "
        "that sits elsewhere ('' : the bone itself)",
    )
    chain: bpy.props.StringProperty(
        name="Chain",
        description=(
            "Further bones (comma-separated, down the hierarchy) sharing this joint's rotation"
        ),
    )
    chain_mode: bpy.props.EnumProperty(
        name="Chain mode",
        items=[
            ("twist", "Twist", "Swing on the first bone, twist spread along the chain"),
            ("bend", "Bend", "The whole rotation spread along the chain"),
        ],
    )


class DANCELM_PG_rig_map(bpy.types.PropertyGroup):
    use_stored: bpy.props.BoolProperty(
        name="Use kept mapping",
        default=False,
        description="Use the mapping kept on this armature instead of auto-detection",
    )
    preset: bpy.props.StringProperty(name="Preset")
    entries: bpy.props.CollectionProperty(type=DANCELM_PG_joint_entry)
    in_place: bpy.props.BoolProperty(
        name="In place",
        default=False,
        description="Keep the root at its place horizontally; only its height moves",
    )
    scale_root: bpy.props.BoolProperty(
        name="Scale root by leg length",
        default=True,
        description="Scale root motion by the rig's leg length relative to SMPL's",
    )
    settings_json: bpy.props.StringProperty(name="Rig settings", default="{}")
    root_motion: bpy.props.StringProperty(
        name="Root motion bone",
        default="",
        description=(
            "Bone keyed with the root translation ('': the top bone of the pelvis's hierarchy)"
        ),
    )
    preset_choice: bpy.props.EnumProperty(name="Preset", items=_preset_items)
    show_all: bpy.props.BoolProperty(name="Show chains and places", default=False)


def target_armature(context):
    """The DanceLM panel's armature (armature_target: the active one unless one is pinned)."""
    return armature_target.panel_armature(context)


class _ArmatureOperator:
    armature: bpy.props.StringProperty(
        name="Armature", description="Armature object (default: the panel's)"
    )

    def target(self, context):
        obj = bpy.data.objects.get(self.armature) if self.armature else target_armature(context)
        if obj is None or obj.type != "ARMATURE":
            self.report(
                {"ERROR"}, f"no armature{' named ' + repr(self.armature) if self.armature else ''}"
            )
            return None
        return obj


class DANCELM_OT_rig_map_keep(_ArmatureOperator, bpy.types.Operator):
    bl_idname = "dancelm.rig_map_keep"
    bl_label = "Keep on armature"
    # The tooltip: Blender's default for it, the docstring, would not fit in 100 columns.
    bl_description = (
        "Keep a mapping on the armature (from a preset or auto-detection) "
        "so it can be edited per joint"
    )
    bl_options = {"REGISTER", "UNDO"}
    preset: bpy.props.StringProperty(
        name="Preset", default="", description="Preset name; empty: the panel's choice"
    )

    def execute(self, context):
        obj = self.target(context)
        if obj is None:
            return {"CANCELLED"}
        name = self.preset or obj.dancelm_rig_map.preset_choice
        try:
            names, parents, heads = mapping_store.hierarchy(obj)
            m = mapping.mapping_for(names, name, parents, heads)
        except ValueError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        old = obj.dancelm_rig_map
        m.in_place, m.scale_root = old.in_place, old.scale_root
        mapping_store.store(obj, m)
        self.report({"INFO"}, f"kept {m.summary()} on '{obj.name}'")
        return {"FINISHED"}


class DANCELM_OT_rig_map_forget(_ArmatureOperator, bpy.types.Operator):
    """Stop using the kept mapping: auto-detect again"""

    bl_idname = "dancelm.rig_map_forget"
    bl_label = "Auto-detect again"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        obj = self.target(context)
        if obj is None:
            return {"CANCELLED"}
        obj.dancelm_rig_map.use_stored = False
        return {"FINISHED"}


class DANCELM_OT_rig_map_save(_ArmatureOperator, bpy.types.Operator, ExportHelper):
    """Save the armature's rig mapping as a JSON file"""

    bl_idname = "dancelm.rig_map_save"
    bl_label = "Save mapping"
    filename_ext = ".json"
    filter_glob: bpy.props.StringProperty(default="*.json", options={"HIDDEN"})

    def execute(self, context):
        obj = self.target(context)
        if obj is None:
            return {"CANCELLED"}
        try:
            mapping.save_json(self.filepath, mapping_store.mapping_for_object(obj))
        except (OSError, ValueError) as e:
            self.report({"ERROR"}, f"saving the mapping failed: {e}")
            return {"CANCELLED"}
        self.report({"INFO"}, f"saved the mapping of '{obj.name}' to {self.filepath}")
        return {"FINISHED"}


class DANCELM_OT_rig_map_load(_ArmatureOperator, bpy.types.Operator, ImportHelper):
    """Load a rig mapping from a JSON file and keep it on the armature"""

    bl_idname = "dancelm.rig_map_load"
    bl_label = "Load mapping"
    bl_options = {"REGISTER", "UNDO"}
    filename_ext = ".json"
    filter_glob: bpy.props.StringProperty(default="*.json", options={"HIDDEN"})

    def execute(self, context):
        obj = self.target(context)
        if obj is None:
            return {"CANCELLED"}
        try:
            m = mapping.load_json(self.filepath, [b.name for b in obj.data.bones])
        except ValueError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        mapping_store.store(obj, m)
        self.report({"INFO"}, f"loaded {m.count} joints onto '{obj.name}'")
        return {"FINISHED"}


def short_joint(joint: str) -> str:
    """ "L shoulder" for left_shoulder: short enough for the joint map's rows."""
    for side, short in (("left_", "L "), ("right_", "R ")):
        if joint.startswith(side):
            return short + joint[len(side) :]
    return joint


def _confidence(value: float) -> str:
    """ " (80%)" after a joint's bone: how sure the engine is (nothing when it is certain)."""
    return "" if value >= 0.999 else f" ({value:.0%})"


def _confidence_icon(value: float) -> str:
    return "NONE" if value >= 0.75 else "ERROR"


def draw_summary(layout, context, obj) -> None:
    """The main panel's rig line: which preset, how many joints (mapping_store.
    mapping_for_object, the same call GenerationJob makes); the details are in the sub-panel."""
    try:
        m = mapping_store.mapping_for_object(obj)
    except ValueError as e:  # a kept mapping naming a bone the rig no longer has
        text_fit.wrapped_label(layout, context, f"Rig: {e}", icon="ERROR")
        return
    icon = "CHECKMARK" if not m.missing else ("ERROR" if m.count == 0 else "INFO")
    text_fit.wrapped_label(layout, context, f"Rig: {m.short_summary()}", icon=icon)


def draw_mapping(layout, context, obj, settings) -> None:
    """The Rig mapping sub-panel's details: the whole summary and the notes, the root motion
    bone, and, unfolded (settings.show_mapping), the joint map: editable once the mapping is
    kept on the armature, read-only while it is auto-detected. The only place the per-joint
    map is shown."""
    s = obj.dancelm_rig_map
    try:
        m = mapping_store.mapping_for_object(obj)
    except ValueError as e:  # a kept mapping naming a bone the rig no longer has
        text_fit.wrapped_label(layout, context, f"Rig: {e}", icon="ERROR")
        m = None
    if m is not None:
        text_fit.wrapped_label(layout, context, m.summary())
        for note in m.notes:
            text_fit.wrapped_label(
                layout, context, note, icon="ERROR" if note.startswith("picked") else "INFO"
            )
        if m.root_motion:
            text_fit.wrapped_label(
                layout, context, f"Root motion on {m.root_motion}", icon="CON_LOCLIKE"
            )
    layout.prop(
        settings, "show_mapping", icon="TRIA_DOWN" if settings.show_mapping else "TRIA_RIGHT"
    )
    if not settings.show_mapping:
        return
    col = layout.column(align=True)
    if s.use_stored and len(s.entries):
        # Each field under a label with the whole bone name: a field cuts long names.
        col.prop(s, "show_all")
        text_fit.wrapped_label(col, context, f"Root motion on: {s.root_motion or '(the top bone)'}")
        col.prop_search(s, "root_motion", obj.data, "bones", text="")
        for e in s.entries:
            text_fit.wrapped_label(
                col,
                context,
                f"{short_joint(e.joint)}: {e.bone or '(not mapped)'}"
                f"{_confidence(e.confidence) if e.bone else ''}",
                icon=_confidence_icon(e.confidence if e.bone else 1.0),
            )
            col.prop_search(e, "bone", obj.data, "bones", text="")
            if s.show_all:
                if e.reason:
                    text_fit.wrapped_label(col, context, f"why: {e.reason}")
                text_fit.wrapped_label(
                    col,
                    context,
                    f"place: {e.position or '(the bone)'}; chain: "
                    f"{e.chain or '(none)'} ({e.chain_mode})",
                )
                col.prop_search(e, "position", obj.data, "bones", text="", icon="PIVOT_CURSOR")
                col.prop(e, "chain", text="", icon="LINKED")
                col.prop(e, "chain_mode", text="")
    elif m is not None:
        text_fit.wrapped_label(
            col, context, "Auto-detected: 'Keep on armature' below to edit", icon="INFO"
        )
        col.prop(s, "show_all", text="Show why")
        for joint in SMPL_JOINTS:
            chain = m.chains.get(joint, [])
            bone = m.bones.get(joint, "(missing)") + (" + " + ", ".join(chain) if chain else "")
            confidence = m.confidence.get(joint, 1.0 if joint in m.bones else 0.0)
            sure = _confidence(confidence) if joint in m.bones else ""
            text_fit.wrapped_label(
                col,
                context,
                f"{short_joint(joint)}: {bone}{sure}",
                icon=_confidence_icon(confidence if joint in m.bones else 1.0),
            )
            if s.show_all and joint in m.reasons:
                text_fit.wrapped_label(col, context, f"why: {m.reasons[joint]}")


class DANCELM_PT_rig_mapping(bpy.types.Panel):
    """Tools for the armature's mapping (the mapping itself is shown in the main panel)."""

    bl_label = "Rig mapping"
    bl_idname = "DANCELM_PT_rig_mapping"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "DanceLM"
    bl_parent_id = "DANCELM_PT_panel"
    bl_options = {"DEFAULT_CLOSED"}
    bl_order = 1

    def draw(self, context):
        layout = self.layout
        obj = target_armature(context)
        if obj is None:
            layout.label(text="Select an armature", icon="INFO")
            return
        draw_mapping(layout, context, obj, context.scene.dancelm)
        s = obj.dancelm_rig_map
        col = layout.column(align=True)
        col.prop(s, "scale_root")
        col.prop(s, "in_place")
        col = layout.column(align=True)
        col.prop(s, "preset_choice", text="")
        col.operator("dancelm.rig_map_keep", icon="PINNED").armature = obj.name
        if s.use_stored:
            col.operator("dancelm.rig_map_forget", icon="UNPINNED").armature = obj.name
        row = layout.row(align=True)
        row.operator("dancelm.rig_map_save", text="Save", icon="EXPORT").armature = obj.name
        row.operator("dancelm.rig_map_load", text="Load", icon="IMPORT").armature = obj.name


classes = (
    DANCELM_PG_joint_entry,
    DANCELM_PG_rig_map,
    DANCELM_OT_rig_map_keep,
    DANCELM_OT_rig_map_forget,
    DANCELM_OT_rig_map_save,
    DANCELM_OT_rig_map_load,
    DANCELM_PT_rig_mapping,
)


def register_properties():
    bpy.types.Object.dancelm_rig_map = bpy.props.PointerProperty(type=DANCELM_PG_rig_map)


def unregister_properties():
    del bpy.types.Object.dancelm_rig_map
