"""A preview video of an armature's motion that renders on a machine without a GPU.

Armatures do not render, so a simple body is built: one mesh with a tapered cylinder along
each bone and a ball at each joint, skinned 1:1 to the bones with an Armature modifier. A
camera follows the pelvis from the front; frames render with Workbench (which Blender
runs on software OpenGL when there is no GPU) or, where that gives no picture, with Cycles
on the CPU at low samples; ffmpeg joins them into an H.264 mp4.
"""
from __future__ import annotations

import math
import os
import shutil
import subprocess
import tempfile

import bmesh
import bpy
from mathutils import Matrix, Vector


def build_body(armature, name: str = "DanceLM body"):
    """A mesh object skinned to `armature`'s bones (every bone gets a segment)."""
    bm = bmesh.new()
    deform = bm.verts.layers.deform.verify()
    groups = []
    for bone in armature.data.bones:
        head, tail = bone.head_local, bone.tail_local
        length = (tail - head).length
        if length < 1e-6:
            continue
        radius = max(0.025, min(0.07, 0.22 * length))
        axis = (tail - head).normalized()
        rot = Vector((0, 0, 1)).rotation_difference(axis).to_matrix().to_4x4()
        mid = Matrix.Translation((head + tail) / 2) @ rot
        before = set(bm.verts)
        bmesh.ops.create_cone(bm, cap_ends=True, cap_tris=False, segments=10, radius1=radius,
                              radius2=radius * 0.75, depth=length * 0.9, matrix=mid)
        bmesh.ops.create_uvsphere(bm, u_segments=10, v_segments=6, radius=radius * 1.1,
                                  matrix=Matrix.Translation(head))
        g = len(groups)
        groups.append(bone.name)
        for v in set(bm.verts) - before:
            v[deform][g] = 1.0
    mesh = bpy.data.meshes.new(name)
    bm.to_mesh(mesh)
    bm.free()
    obj = bpy.data.objects.new(name, mesh)
    for g in groups:
        obj.vertex_groups.new(name=g)
    armature.users_collection[0].objects.link(obj)
    obj.matrix_world = armature.matrix_world.copy()
    obj.parent = armature
    obj.matrix_parent_inverse = armature.matrix_world.inverted()
    mod = obj.modifiers.new("Armature", "ARMATURE")
    mod.object = armature
    mat = bpy.data.materials.new(name + " material")
    mat.diffuse_color = (0.85, 0.45, 0.2, 1.0)
    mesh.materials.append(mat)
    for poly in mesh.polygons:
        poly.use_smooth = True
    return obj


def stage(scene, armature, follow_bone: str):
    """Ground, light and a camera that follows `follow_bone` horizontally, from the front."""
    collection = scene.collection
    ground_mesh = bpy.data.meshes.new("DanceLM ground")
    bm = bmesh.new()
    bmesh.ops.create_grid(bm, x_segments=1, y_segments=1, size=20.0)
    bm.to_mesh(ground_mesh)
    bm.free()
    ground = bpy.data.objects.new("DanceLM ground", ground_mesh)
    gmat = bpy.data.materials.new("DanceLM ground material")
    gmat.diffuse_color = (0.55, 0.58, 0.62, 1.0)
    ground_mesh.materials.append(gmat)
    collection.objects.link(ground)

    sun = bpy.data.objects.new("DanceLM sun", bpy.data.lights.new("DanceLM sun", "SUN"))
    sun.data.energy = 3.0
    sun.rotation_euler = (math.radians(50), math.radians(10), math.radians(30))
    collection.objects.link(sun)

    pivot = bpy.data.objects.new("DanceLM camera pivot", None)
    collection.objects.link(pivot)
    follow = pivot.constraints.new("COPY_LOCATION")
    follow.target = armature
    follow.subtarget = follow_bone
    follow.use_z = False
    cam = bpy.data.objects.new("DanceLM camera", bpy.data.cameras.new("DanceLM camera"))
    cam.data.lens = 40
    collection.objects.link(cam)
    cam.parent = pivot
    cam.location = (0.0, -4.8, 1.0)
    cam.rotation_euler = (math.radians(88), 0.0, 0.0)
    scene.camera = cam
    if scene.world is None:
        scene.world = bpy.data.worlds.new("DanceLM world")
    scene.world.color = (0.25, 0.27, 0.3)
    return cam


def configure(scene, engine: str, width: int, height: int):
    r = scene.render
    r.engine = engine
    r.resolution_x, r.resolution_y, r.resolution_percentage = width, height, 100
    r.image_settings.file_format = "PNG"
    if engine == "CYCLES":
        scene.cycles.device = "CPU"
        scene.cycles.samples = 8
        scene.cycles.use_denoising = False  # Debian's Blender is built without OpenImageDenoise
        scene.cycles.max_bounces = 2
        if scene.world is not None:
            scene.world.use_nodes = False


def _has_picture(path: str) -> bool:
    """False for a missing or single-coloured image (what a failed GL context leaves)."""
    if not os.path.exists(path):
        return False
    image = bpy.data.images.load(path)
    try:
        import numpy as np

        pixels = np.empty(len(image.pixels), dtype=np.float32)
        image.pixels.foreach_get(pixels)
        return float(pixels.reshape(-1, 4)[:, :3].std()) > 1e-3
    finally:
        bpy.data.images.remove(image)


def render_video(scene, armature, out_path: str, frame_start: int, frame_end: int,
                 follow_bone: str, engine: str = "AUTO", size=(480, 360)) -> str:
    """Renders frames frame_start..frame_end of `armature` to an mp4 at `out_path`.
    engine: BLENDER_WORKBENCH, CYCLES, or AUTO (Workbench if it renders here, else Cycles).
    Returns the engine used."""
    if shutil.which("ffmpeg") is None:
        raise RuntimeError("ffmpeg is not installed (needed to join the preview frames)")
    build_body(armature)
    stage(scene, armature, follow_bone)
    fps = scene.render.fps / scene.render.fps_base
    with tempfile.TemporaryDirectory(prefix="dancelm-preview-") as tmp:
        candidates = ["BLENDER_WORKBENCH", "CYCLES"] if engine == "AUTO" else [engine]
        for engine in candidates:
            configure(scene, engine, *size)
            scene.frame_set(frame_start)
            scene.render.filepath = os.path.join(tmp, "frame_00000.png")
            try:
                bpy.ops.render.render(write_still=True)
            except RuntimeError:
                continue
            if _has_picture(scene.render.filepath):
                break
        else:
            raise RuntimeError(f"no engine of {', '.join(candidates)} rendered a picture")
        for i, frame in enumerate(range(frame_start + 1, frame_end + 1), start=1):
            scene.frame_set(frame)
            scene.render.filepath = os.path.join(tmp, f"frame_{i:05d}.png")
            bpy.ops.render.render(write_still=True)
        partial = out_path + ".part.mp4"
        cmd = ["ffmpeg", "-loglevel", "error", "-y", "-framerate", f"{fps:g}",
               "-i", os.path.join(tmp, "frame_%05d.png"), "-c:v", "libx264", "-pix_fmt", "yuv420p",
               "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", partial]
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            raise RuntimeError(f"ffmpeg failed: {done.stderr.strip().splitlines()[-1:]}")
        os.replace(partial, out_path)
    return engine
