"""Renders the README's "Retargeting onto your rig" picture: a CMU take (SMPL space, read
with the native BVH reader) retargeted onto a Mixamo-named character whose rest pose is an
A-pose, shown as a strip of poses next to each other.

    xvfb-run -a blender --background --factory-startup \
        --python scripts/blender/render_retarget_example.py -- \
        --bvh ../shared/data/cmu/05_20_cgspeed-mb.bvh --out docs/images/retarget_mixamo.png
"""

import argparse
import os
import random
import runpy

import bpy

# Blender's --python puts no folder on sys.path: the loader beside this file does.
runpy.run_path(os.path.join(os.path.dirname(os.path.abspath(__file__)), "blender_addon.py"))
import blender_addon
import retarget_rigs


def main(argv) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bvh", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--poses", type=int, default=5)
    ap.add_argument("--step", type=int, default=40, help="frames between the poses shown")
    ap.add_argument("--start", type=int, default=120)
    a = ap.parse_args(argv)
    dancelm = blender_addon.ensure_addon()
    dn = dancelm.native_loader.native()
    scene = bpy.context.scene
    for o in list(scene.objects):
        bpy.data.objects.remove(o)
    clip = dn.read_bvh(a.bvh).resample(30.0)
    frames = [a.start + k * a.step for k in range(a.poses)]
    if frames[-1] >= clip.frames:
        raise SystemExit(f"{a.bvh}: {clip.frames} frames, too short for the poses asked")
    shown = []
    for k, f in enumerate(frames):
        obj = retarget_rigs.mixamo(dancelm, f"mixamo_{k}", random.Random(k), arm_down_deg=45)
        mapping = dancelm.mapping_store.mapping_for_object(obj)
        mapping.in_place = True  # the poses stand side by side
        rig = dancelm.rig_io.RigIO(obj, mapping)
        action = bpy.data.actions.new(obj.name)
        one = clip.slice(f, f + 1)
        rig.write_clip(action, one, [1], 0)
        dancelm.action_compat.assign_action(obj, action)
        obj.location.x += 1.1 * k
        dancelm.preview.build_body(obj)
        shown.append(obj)
        print(f"pose {k}: frame {f}, {mapping.summary()}")
    scene.frame_set(1)
    cam = dancelm.preview.stage(scene, shown[len(shown) // 2], "mixamorig:Hips")
    cam.location = (0.0, -7.5, 0.9)
    cam.data.lens = 32
    cam.data.sensor_fit = "AUTO"  # this wide strip is framed by its width, not by the rig's height
    dancelm.preview.configure(scene, "BLENDER_WORKBENCH", 800, 300)
    scene.render.filepath = os.path.abspath(a.out)
    bpy.ops.render.render(write_still=True)
    print("wrote", scene.render.filepath)
    return 0


blender_addon.run_script(main)
