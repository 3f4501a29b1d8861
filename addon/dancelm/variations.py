"""The variations of the last run, side by side: one row per generated action, a click
switches the armature to it, "Keep" marks the ones to keep and "Delete the others" removes
every other variation of the run (the one on the armature always stays). The animator's
own action is never touched.

The list lives on the scene (scene.dancelm.results, results_armature); the operator records
it after every successful run (record()).
"""

from __future__ import annotations

import bpy

from .action_compat import assign_action


class DANCELM_PG_variation(bpy.types.PropertyGroup):
    action: bpy.props.PointerProperty(name="Action", type=bpy.types.Action)
    label: bpy.props.StringProperty(name="Label", description="Short name shown in the list")
    keep: bpy.props.BoolProperty(
        name="Keep", default=False, description="Keep this variation when deleting the others"
    )


def record(settings, obj, actions, seed: int) -> None:
    """Makes `actions` (one per variation, in order) the list of the last run on `obj`."""
    settings.results.clear()
    for k, action in enumerate(actions):
        item = settings.results.add()
        item.action = action
        item.label = f"v{k + 1} \u00b7 seed {seed}"
    settings.results_armature = obj


def listed(settings) -> list:
    """(index, item) of the list's entries whose action still exists."""
    return [(k, item) for k, item in enumerate(settings.results) if item.action is not None]


def assigned_action(settings):
    obj = settings.results_armature
    ad = obj.animation_data if obj is not None else None
    return ad.action if ad is not None else None


def draw(layout, settings) -> None:
    items = listed(settings)
    if not items:
        layout.label(text="No variations yet", icon="INFO")
        return
    active = assigned_action(settings)
    col = layout.column(align=True)
    for k, item in items:
        row = col.split(factor=0.7, align=True)  # a row would give "Keep" half the width
        on = item.action == active
        op = row.operator(
            "dancelm.use_variation",
            text=item.label,
            depress=on,
            icon="RADIOBUT_ON" if on else "RADIOBUT_OFF",
        )
        op.index = k
        row.prop(item, "keep", text="Keep", toggle=True)
    layout.operator("dancelm.delete_other_variations", icon="TRASH")


class DANCELM_OT_use_variation(bpy.types.Operator):
    """Put this variation on the armature"""

    bl_idname = "dancelm.use_variation"
    bl_label = "Use variation"
    bl_options = {"REGISTER", "UNDO"}

    index: bpy.props.IntProperty(name="Index", default=0, min=0)

    @classmethod
    def description(cls, context, properties):
        settings = context.scene.dancelm
        if (
            0 <= properties.index < len(settings.results)
            and settings.results[properties.index].action
        ):
            return f"Put action '{settings.results[properties.index].action.name}' on the armature"
        return cls.__doc__

    def execute(self, context):
        settings = context.scene.dancelm
        obj = settings.results_armature
        if obj is None or not (0 <= self.index < len(settings.results)):
            self.report({"ERROR"}, f"no variation {self.index + 1} in the last run")
            return {"CANCELLED"}
        action = settings.results[self.index].action
        if action is None:
            self.report({"ERROR"}, f"variation {self.index + 1} was deleted")
            return {"CANCELLED"}
        assign_action(obj, action)
        return {"FINISHED"}


class DANCELM_OT_delete_other_variations(bpy.types.Operator):
    """Delete the variations of the last run that are neither kept nor on the armature"""

    bl_idname = "dancelm.delete_other_variations"
    bl_label = "Delete the others"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        settings = context.scene.dancelm
        active = assigned_action(settings)
        doomed = [
            item.action for _, item in listed(settings) if not item.keep and item.action != active
        ]
        names = [a.name for a in doomed]
        for action in doomed:
            bpy.data.actions.remove(action)
        for k in reversed(range(len(settings.results))):
            if settings.results[k].action is None:
                settings.results.remove(k)
        kept = ", ".join(item.label for _, item in listed(settings))
        self.report({"INFO"}, f"deleted {len(names)} variation(s); kept {kept or 'none'}")
        return {"FINISHED"}


classes = (DANCELM_PG_variation, DANCELM_OT_use_variation, DANCELM_OT_delete_other_variations)
