"""Scenario: dancelm.generate_continuation over settings drawn at random on the pytest side
(tests/blender/test_operator_properties.py, hypothesis), all in this one Blender session:
each run either finishes, with a new action whose keys are all finite, or reports an error
(RuntimeError from the operator) with the scene's actions unchanged."""

import bpy
import common
import numpy as np

args = common.arguments()
addon, dn, prefs = common.install_with_model(args)
scene, obj = common.build_scene(addon, fps=30, prompt_end=24, control_end=96, name="Armature")


def actions():
    return sorted(a.name for a in bpy.data.actions)


def finite_keys(action) -> bool:
    for fc in addon.action_compat.action_fcurves(action, obj):
        co = np.zeros(2 * len(fc.keyframe_points))
        fc.keyframe_points.foreach_get("co", co)
        if not np.isfinite(co).all():
            return False
    return True


result = []
for props in args["cases"]:
    props = {k: (float("nan") if v == "nan" else v) for k, v in props.items()}
    props.update(armature="Armature", model_path=args["model"])
    before = actions()
    source = obj.animation_data.action
    outcome = {}
    try:
        ret = bpy.ops.dancelm.generate_continuation(**props)
        outcome["ret"] = sorted(ret)
    except (RuntimeError, TypeError, ValueError) as e:
        outcome["error"] = f"{type(e).__name__}: {e}"
    new = [a for a in bpy.data.actions if a.name not in before]
    outcome["new_actions"] = len(new)
    outcome["finite"] = all(finite_keys(a) for a in new)
    outcome["unchanged_on_error"] = "error" not in outcome or (actions() == before)
    # Back to the prompt for the next case.
    obj.animation_data.action = source
    for a in new:
        bpy.data.actions.remove(a)
    result.append(outcome)
common.finish(args, {"outcomes": result})
