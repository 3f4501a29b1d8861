"""Builds the demo's scene in headless Blender and saves it (scripts/demo.sh runs it):

    blender --background --factory-startup --python scripts/demo_scene.py -- \\
        --out scene.blend [--prompt-end 60] [--gesture-end 300] [--fps 30]

An armature with SMPL's names and proportions (the add-on's smpl_rig), and a short arm
gesture keyed by hand with keyframe_insert, as an animator would: both arms rise from the
sides and wave, keyed every 10 frames through the prompt and the range to be generated
(the keys there drive the arms of the continuation; the rest of the body is generated).
The scene's frame range is the prompt.
"""
from __future__ import annotations

import argparse
import math
import os
import sys

import bpy
from mathutils import Matrix

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def addon_package():
    import importlib

    import addon_utils

    if hasattr(bpy.types, "DANCELM_OT_generate_continuation"):
        cls = bpy.types.DANCELM_OT_generate_continuation
        return sys.modules[cls.__module__.rsplit(".", 1)[0]]
    for mod in addon_utils.modules():
        if mod.__name__.split(".")[-1] == "dancelm":
            addon_utils.enable(mod.__name__, default_set=False)
            return importlib.import_module(mod.__name__)
    sys.path.insert(0, os.path.join(REPO, "addon"))
    os.environ.setdefault("DANCELM_BUILD_DIR", os.path.join(REPO, "build"))
    package = importlib.import_module("dancelm")
    package.register()
    return package


def key_arm(pose_bone, frame: int, rotation) -> None:
    """Keys a rotation given in armature axes (the bone's parent at rest) as the pose
    bone's local rotation."""
    rest = pose_bone.bone.matrix_local.to_3x3()
    pose_bone.rotation_quaternion = (rest.inverted() @ rotation @ rest).to_quaternion()
    pose_bone.keyframe_insert("rotation_quaternion", frame=frame, group=pose_bone.name)


def main(argv) -> int:
    p = argparse.ArgumentParser(prog="demo_scene.py")
    p.add_argument("--out", required=True)
    p.add_argument("--fps", type=int, default=30)
    p.add_argument("--prompt-end", type=int, default=60)
    p.add_argument("--gesture-end", type=int, default=300)
    args = p.parse_args(argv)

    bpy.ops.wm.read_homefile(use_empty=True)
    addon = addon_package()
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = args.fps, 1.0
    scene.frame_start, scene.frame_end = 1, args.prompt_end
    rig = addon.smpl_rig.create_smpl_armature("SMPL")
    pose = rig.pose.bones
    # The gesture: from arms at the sides (SMPL's T-pose arms lowered 70 degrees about the
    # front-back axis) rising above the shoulders, forearms waving forward and back, one key
    # every 10 frames. The body faces -Y, its left is +X.
    for frame in range(1, args.gesture_end + 1, 10):
        t = (frame - 1) / args.fps
        rise = min(1.0, t / 1.5)
        lower = math.radians(70) * (1.0 - rise) - math.radians(25) * rise
        wave = math.radians(35) * math.sin(2 * math.pi * t / 1.3) * rise
        key_arm(pose["left_shoulder"], frame, Matrix.Rotation(lower, 3, "Y"))
        key_arm(pose["right_shoulder"], frame, Matrix.Rotation(-lower, 3, "Y"))
        key_arm(pose["left_elbow"], frame, Matrix.Rotation(-math.radians(30) - wave, 3, "Z"))
        key_arm(pose["right_elbow"], frame, Matrix.Rotation(math.radians(30) + wave, 3, "Z"))
    out = os.path.abspath(args.out)
    bpy.ops.wm.save_as_mainfile(filepath=out + ".part.blend")
    os.replace(out + ".part.blend", out)
    print(f"demo_scene.py: wrote {out} (armature 'SMPL', prompt 1-{args.prompt_end}, "
          f"arm keys 1-{args.gesture_end})")
    return 0


if __name__ == "__main__":
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    code = main(argv)
    sys.modules.pop("__mp_main__", None)
    if code:
        sys.exit(code)
