"""Scenario: install and enable the add-on from its zip; check what it registers, draw the
sidebar panel and its sub-panels into a recording layout, run the panel's button with the
properties it carries (model from the add-on preference), and cancel a run from its
progress callback as ESC does."""

import os

import bpy
import common

args = common.arguments()
addon = common.install_addon(args["zip"])
result = {
    "enabled": "dancelm" in bpy.context.preferences.addons,
    "operator": hasattr(bpy.types, "DANCELM_OT_generate_continuation"),
    "panel": hasattr(bpy.types, "DANCELM_PT_panel"),
    "addon_dir": os.path.dirname(addon.__file__),
    "bundled_model": os.path.isfile(addon.models.BUNDLED_MODEL),
}
dn = addon.native_loader.native()
result["native_in_addon"] = os.path.dirname(dn.__file__).startswith(result["addon_dir"])

# The generation parameters as the panel's settings and the operator declare them (both are
# made from core/params): default, limits (the panel's hard, the operator's soft) and label.
panel_props = bpy.types.Scene.bl_rna.properties["dancelm"].fixed_type.properties
op_props = bpy.ops.dancelm.generate_continuation.get_rna_type().properties
result["params"] = {
    p.name: {
        "definition": [p.default, p.min, p.max, p.label],
        "panel": [
            panel_props[p.name].default,
            getattr(panel_props[p.name], "hard_min", None),  # a bool has none
            getattr(panel_props[p.name], "hard_max", None),  # a bool has none
            panel_props[p.name].name,
        ],
        "operator": [
            op_props[p.name].default,
            getattr(op_props[p.name], "soft_min", None),
            getattr(op_props[p.name], "soft_max", None),
            op_props[p.name].name,
        ],
    }
    for p in addon.params.PARAMS
}
result["condition_props"] = [g for g in dn.CONDITION_GROUPS if g in op_props and g in panel_props]

prefs = bpy.context.preferences.addons["dancelm"].preferences
prefs.model_path = args["model"]
prefs.threads = 1

scene, obj = common.build_scene(addon, fps=30, prompt_end=24, control_end=60)
s = scene.dancelm
s.armature = obj
s.frames = 36
s.genre = "salsa"
s.controlled.left_elbow = True
s.controlled.left_shoulder = True
s.seed = 5
s.variations = 2
s.show_mapping = True
s.show_left_arm = True  # the left arm group unfolded: its joints by bone name


log = common.draw_panel(addon.panel.DANCELM_PT_panel)
result["labels"] = log["labels"]
result["props"] = log["props"]
for sub in (
    addon.panel.DANCELM_PT_sampling,
    addon.panel.DANCELM_PT_model,
    addon.mapping_panel.DANCELM_PT_rig_mapping,
):
    drawn = common.draw_panel(sub)
    result.setdefault("sub_labels", []).extend(drawn["labels"])
    result.setdefault("sub_props", []).extend(drawn["props"])
button = common.button(log, "dancelm.generate_from_panel")
result["button"] = button

before = sorted(a.name for a in bpy.data.actions)
ret = bpy.ops.dancelm.generate_from_panel(**button)
result["button_ret"] = sorted(ret)
result["button_actions"] = sorted(set(a.name for a in bpy.data.actions) - set(before))

# Cancelling: the progress callback asks to stop after two frames, as ESC does.
job = addon.job.GenerationJob(
    scene, addon.job.Settings(armature=obj.name, frames=60, model_path=args["model"], threads=1)
)
seen = []
try:
    job.run(progress=lambda done, total: seen.append(done) or len(seen) < 2)
    result["cancel"] = "not cancelled"
except dn.Cancelled:
    result["cancel"] = "cancelled"
result["cancel_progress_calls"] = len(seen)
token = dn.CancelToken()
token.cancel()
try:
    job.run(cancel=token)
    result["cancel_token"] = "not cancelled"
except dn.Cancelled:
    result["cancel_token"] = "cancelled"
result["unchanged_after_cancel"] = sorted(a.name for a in bpy.data.actions) == sorted(
    before + result["button_actions"]
)

# The add-on's rotation conversions against Blender's own pose evaluation, in every mode.
import numpy as np  # noqa: E402

rng = np.random.default_rng(0)
pb = obj.pose.bones["left_wrist"]
worst = 0.0
for mode in addon.rotations.EULER_ORDERS + ("QUATERNION", "AXIS_ANGLE"):
    pb.rotation_mode = mode
    for _ in range(5):
        if mode == "QUATERNION":
            v = rng.normal(size=4)
            pb.rotation_quaternion = v
            mine = addon.rotations.quat_to_matrix(v[None])[0]
        elif mode == "AXIS_ANGLE":
            v = np.concatenate([[rng.uniform(-3, 3)], rng.normal(size=3)])
            pb.rotation_axis_angle = v
            mine = addon.rotations.axis_angle_to_matrix(v[None])[0]
        else:
            v = rng.uniform(-3, 3, size=3)
            pb.rotation_euler = v
            mine = addon.rotations.euler_to_matrix(v[None], mode)[0]
            back = addon.rig_io.matrix_to_euler(mine[None], mode)[0]
            worst = max(
                worst,
                float(np.abs(addon.rotations.euler_to_matrix(back[None], mode)[0] - mine).max()),
            )
        theirs = np.array([list(r) for r in pb.matrix_basis.to_3x3()])
        worst = max(worst, float(np.abs(mine - theirs).max()))
        q = addon.rotations.matrix_to_quat(mine[None])
        worst = max(worst, float(np.abs(addon.rotations.quat_to_matrix(q)[0] - mine).max()))
        aa = addon.rotations.quat_to_axis_angle(q)
        worst = max(worst, float(np.abs(addon.rotations.axis_angle_to_matrix(aa)[0] - mine).max()))
result["rotation_modes_max_error"] = worst

bpy.ops.preferences.addon_disable(module="dancelm")
result["disabled_operator_gone"] = not hasattr(bpy.types, "DANCELM_OT_generate_continuation")
common.finish(args, result)
