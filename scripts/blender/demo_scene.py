"""Builds the demo's scene in headless Blender and saves it (scripts/demo.sh runs it):

    blender --background --factory-startup --python scripts/blender/demo_scene.py -- \\
        --out scene.blend [--take ../shared/data/cmu/60_13_scaled.bvh] [--take-start 4] \\
        [--prompt-end 60] [--gesture-end 300] [--fps 30]

An armature with SMPL's names and proportions (the add-on's smpl_rig). With --take, the
prompt (frames 1 to --prompt-end) is real dance: that many frames of a BVH take from
--take-start seconds on, read by the native BVH reader and retargeted onto the rig with
the add-on's rig_io (the code the add-on uses), turned to face the camera (-Y) on average
and moved to start over the origin. Without it the prompt is the rest pose.
Then a short arm gesture keyed by hand with keyframe_insert, as an animator would: both
arms go to the sides, rise and wave, keyed every 10 frames up to --gesture-end (from
frame 1 with the rest-pose prompt, after the prompt with a take); the keys after the
prompt drive the arms of the continuation, the rest of the body is generated.
The scene's frame range is the prompt.
"""

from __future__ import annotations

import argparse
import math
import os
import runpy
import sys

import bpy
import numpy as np
from mathutils import Matrix

# Blender's --python puts no folder on sys.path: the loader beside this file does.
runpy.run_path(os.path.join(os.path.dirname(os.path.abspath(__file__)), "blender_addon.py"))
import blender_addon

from dancelm_tools.output_paths import write_via_temporary


def addon_package():
    return blender_addon.ensure_addon()


def key_arm(pose_bone, frame: int, rotation) -> None:
    """Keys a rotation given in armature axes (the bone's parent at rest) as the pose
    bone's local rotation, in the quaternion hemisphere of the bone's current value (the
    key before), so the curve between the two turns the short way."""
    rest = pose_bone.bone.matrix_local.to_3x3()
    q = (rest.inverted() @ rotation @ rest).to_quaternion()
    if q.dot(pose_bone.rotation_quaternion) < 0.0:
        q.negate()
    pose_bone.rotation_quaternion = q
    pose_bone.keyframe_insert("rotation_quaternion", frame=frame, group=pose_bone.name)


def _rotation_about_up(angle: float) -> np.ndarray:
    """A rotation about SMPL's up axis (+Y)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def prompt_from_take(dn, path: str, start_s: float, frames: int, fps: float):
    """`frames` frames of the BVH take at `path` from `start_s` seconds on, at `fps`, as a
    Clip in SMPL space facing +Z (the camera) on average and starting over the origin."""
    clip = dn.read_bvh(path).resample(float(fps))
    first = int(round(start_s * fps))
    if first < 0 or first + frames > clip.frames:
        raise ValueError(
            f"{path}: {clip.frames / fps:.1f} s at {fps:g} fps, too short for {frames} frames "
            f"from {start_s:g} s"
        )
    clip = clip.slice(first, first + frames)
    trans, rotations = np.array(clip.trans), np.array(clip.rotations)
    root = [np.asarray(dn.axis_angle_to_matrix(r)) for r in rotations[:, 0]]
    forward = np.sum([m[:, 2] for m in root], axis=0)  # SMPL faces +Z at rest
    turn = _rotation_about_up(-math.atan2(forward[0], forward[2]))
    rotations[:, 0] = [dn.matrix_to_axis_angle(turn @ m) for m in root]
    start = trans[0] * np.array([1.0, 0.0, 1.0])  # keep the height: the floor stays the floor
    trans = (trans - start) @ turn.T
    return dn.Clip(float(fps), trans, rotations)


def key_prompt(addon, rig, clip) -> None:
    """Writes `clip` onto a new action of `rig` over frames 1..clip.frames with the
    add-on's rig_io, and assigns the action."""
    action = bpy.data.actions.new(rig.name + "Action")
    mapping = addon.mapping_store.mapping_for_object(rig)
    addon.rig_io.RigIO(rig, mapping).write_clip(action, clip, range(1, clip.frames + 1), 0)
    addon.action_compat.assign_action(rig, action)


def main(argv) -> int:
    p = argparse.ArgumentParser(prog="demo_scene.py")
    p.add_argument("--out", required=True)
    p.add_argument("--fps", type=int, default=30)
    p.add_argument("--prompt-end", type=int, default=60)
    p.add_argument("--gesture-end", type=int, default=300)
    p.add_argument("--take", help="a BVH take whose motion is the prompt (default: the rest pose)")
    p.add_argument(
        "--take-start", type=float, default=4.0, help="seconds into the take (default 4)"
    )
    args = p.parse_args(argv)
    if args.take is not None and not os.path.isfile(args.take):
        print(f"demo_scene.py: error: --take: no such file '{args.take}'", file=sys.stderr)
        return 2

    bpy.ops.wm.read_homefile(use_empty=True)
    addon = addon_package()
    scene = bpy.context.scene
    scene.render.fps, scene.render.fps_base = args.fps, 1.0
    scene.frame_start, scene.frame_end = 1, args.prompt_end
    rig = addon.smpl_rig.create_smpl_armature("SMPL")
    pose = rig.pose.bones
    if args.take is not None:
        dn = addon.native_loader.native()
        try:
            clip = prompt_from_take(dn, args.take, args.take_start, args.prompt_end, args.fps)
        except ValueError as e:
            print(f"demo_scene.py: error: --take: {e}", file=sys.stderr)
            return 2
        key_prompt(addon, rig, clip)
        scene.frame_set(args.prompt_end)  # the gesture's first keys turn from the take's last pose
        gesture_from = args.prompt_end
        prompt_text = (
            f"prompt 1-{args.prompt_end}: {os.path.basename(args.take)} from "
            f"{args.take_start:g} s, retargeted"
        )
    else:
        gesture_from = 1
        prompt_text = f"prompt 1-{args.prompt_end}: the rest pose"
    # The gesture: from arms at the sides (SMPL's T-pose arms lowered 70 degrees about the
    # front-back axis) rising above the shoulders, forearms waving forward and back, one key
    # every 10 frames. The body faces -Y, its left is +X. The elbows stay bent 10 to 80
    # degrees, inside the range of bends that dance data (and so a model's tokenizer) covers.
    first_key = gesture_from + (10 if args.take is not None else 0)
    for frame in range(first_key, args.gesture_end + 1, 10):
        t = (frame - gesture_from) / args.fps
        rise = min(1.0, t / 1.5)
        lower = math.radians(70) * (1.0 - rise) - math.radians(25) * rise
        bend = math.radians(45) + math.radians(35) * math.sin(2 * math.pi * t / 1.3) * rise
        key_arm(pose["left_shoulder"], frame, Matrix.Rotation(lower, 3, "Y"))
        key_arm(pose["right_shoulder"], frame, Matrix.Rotation(-lower, 3, "Y"))
        key_arm(pose["left_elbow"], frame, Matrix.Rotation(-bend, 3, "Z"))
        key_arm(pose["right_elbow"], frame, Matrix.Rotation(bend, 3, "Z"))
    out = os.path.abspath(args.out)
    with write_via_temporary(out) as tmp:  # <out>.part.blend: Blender saves only .blend names
        bpy.ops.wm.save_as_mainfile(filepath=tmp)
    print(f"demo_scene.py: {prompt_text}")
    print(
        f"demo_scene.py: wrote {out} (armature 'SMPL', prompt 1-{args.prompt_end}, "
        f"arm gesture keys {first_key}-{args.gesture_end})"
    )
    return 0


if __name__ == "__main__":
    blender_addon.run_script(main)
