"""Scenario: install the add-on, key an SMPL-named rig, and generate with a model that has
contact channels twice, "Feet on the floor" on and off (same seed). Reports the checkbox and
the operators' property, the contact properties keyed in each action, and how fast the feet
those properties mark as planted move in the scene with the step on and off."""

import bpy
import common
import numpy as np

args = common.arguments()
addon = common.install_addon(args["zip"])
frames = args["frames"]
scene, obj = common.build_scene(addon, fps=30, prompt_end=24, control_end=24 + frames)
result = {"blender": bpy.app.version_string}

prop = scene.dancelm.bl_rna.properties["feet_on_floor"]
result["panel_property"] = {"type": prop.type, "default": prop.default, "name": prop.name}
result["operator_defaults"] = {
    op: getattr(bpy.ops.dancelm, op).get_rna_type().properties["feet_on_floor"].default
    for op in ("generate_continuation", "generate_from_panel")
}
result["sampling_panel_draws_it"] = "feet_on_floor" in open(addon.panel.__file__).read()

names = addon.core.contact.CONTACT_PROPERTIES
gen = list(range(25, 25 + frames))
obj_name = obj.name
result["runs"] = {}
for on in (True, False):
    ret = bpy.ops.dancelm.generate_continuation(
        armature=obj_name,
        frames=frames,
        seed=5,
        model_path=args["model"],
        threads=1,
        feet_on_floor=on,
    )
    obj = bpy.data.objects[obj_name]
    action = obj.animation_data.action
    fcurves = {fc.data_path: fc for fc in addon.action_compat.action_fcurves(action, obj)}
    run = {"ret": sorted(ret), "action": action.name}
    run["object_has"] = [n in obj.keys() for n in names]
    keys = {}
    for name in names:
        fc = fcurves.get(f'["{name}"]')
        if fc is None:
            keys[name] = None
            continue
        co = np.empty(2 * len(fc.keyframe_points))
        fc.keyframe_points.foreach_get("co", co)
        keys[name] = {
            "frames": co[0::2].tolist(),
            "values": co[1::2].tolist(),
            "constant": all(k.interpolation == "CONSTANT" for k in fc.keyframe_points),
        }
    run["keys"] = keys
    # The feet the action marks as planted, frame to frame in the scene (metres per frame,
    # horizontal), and the pelvis's path.
    speeds, pelvis = [], []
    previous = None
    for f in gen:
        scene.frame_set(f)
        world = obj.matrix_world
        ankles = [world @ obj.pose.bones[j].head for j in ("left_ankle", "right_ankle")]
        planted = [fcurves[f'["{n}"]'].evaluate(f) > 0.5 for n in names] if keys[names[0]] else []
        if previous is not None and planted:
            for foot in range(2):
                if planted[foot] and previous[1][foot]:
                    d = ankles[foot] - previous[0][foot]
                    speeds.append(float(np.hypot(d.x, d.y)))  # Blender's Z is up
        previous = (ankles, planted)
        pelvis.append(list(world @ obj.pose.bones["pelvis"].head))
    run["planted_speeds"] = speeds
    run["pelvis"] = pelvis
    result["runs"]["on" if on else "off"] = run
common.finish(args, result)
