"""Preview pictures of an armature's motion that render on a machine without a GPU.

Armatures do not render, so a simple body is built: one mesh with a tapered cylinder along
each bone and a ball at each joint, skinned 1:1 to the bones with an Armature modifier. A
camera follows the pelvis from the front at a distance set from the rig's height, so the
whole body is in view and a standing body fills about two thirds of the picture's height.
Each frame is labelled, top left, "prompt" (blue) or "generated" (green) with its scene
frame, by Blender's stamp. Frames render with Workbench (which Blender runs on software
OpenGL when there is no GPU) or, where that gives no picture, with Cycles on the CPU at
low samples; ffmpeg joins them into an H.264 mp4 or tiles some into a contact sheet.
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

from .core.native_loader import native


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
        bmesh.ops.create_cone(
            bm,
            cap_ends=True,
            cap_tris=False,
            segments=10,
            radius1=radius,
            radius2=radius * 0.75,
            depth=length * 0.9,
            matrix=mid,
        )
        bmesh.ops.create_uvsphere(
            bm, u_segments=10, v_segments=6, radius=radius * 1.1, matrix=Matrix.Translation(head)
        )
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


# The picture's height covers this many times the rig's standing height at the body's
# distance: a standing body fills about 0.69 of it, and raised arms (about a quarter of the
# height above the head), jumps and crouches stay in view.
VIEW_HEIGHT_PER_RIG_HEIGHT = 1.45
# The camera's height above the floor, as a fraction of the rig's height: the picture shows
# from a little below the feet to well above the head.
CAMERA_HEIGHT_PER_RIG_HEIGHT = 0.55
# A rig stands this far at most above its lowest bone point (soles, foot bones' radius).
MAX_CLEARANCE = 0.05


def _bone_points(armature, rest: bool):
    """World positions of every bone's head and tail, at rest or as posed."""
    mw = armature.matrix_world
    if rest:
        points = [p for b in armature.data.bones for p in (b.head_local, b.tail_local)]
    else:
        points = [p for b in armature.pose.bones for p in (b.head, b.tail)]
    return [mw @ p for p in points]


def _bone_points_z(armature, rest: bool):
    return [p.z for p in _bone_points(armature, rest)]


def rig_height(armature) -> float:
    """The height the armature's bones span at rest, in world space (metres)."""
    zs = _bone_points_z(armature, rest=True)
    if not zs or max(zs) - min(zs) < 1e-3:
        raise RuntimeError(f"armature '{armature.name}' has no bones spanning a height to frame")
    return max(zs) - min(zs)


def floor_height(scene, armature, frames) -> float:
    """Where the ground goes: the one floor rule (dancelm_native.floor_of_series,
    docs/TRAINING.md "Floor and foot contact") over `frames` (the prompt: the floor that the
    prompt stands on), per frame the lowest bone point and its speed, less the rig's
    clearance at rest (how far its lowest bone point is above z = 0, at most MAX_CLEARANCE).
    0 without frames."""
    import numpy as np

    frames = list(frames)
    if not frames:
        return 0.0
    clearance = min(MAX_CLEARANCE, max(0.0, min(_bone_points_z(armature, rest=True))))
    points = []
    for frame in frames:
        scene.frame_set(frame)
        points.append([tuple(p) for p in _bone_points(armature, rest=False)])
    p = np.asarray(points)  # (frames, points, 3)
    fps = scene.render.fps / scene.render.fps_base
    t = np.arange(len(frames))
    low = p[t, :, 2].argmin(axis=1)
    a, b = np.maximum(t - 1, 0), np.minimum(t + 1, len(frames) - 1)
    step = np.linalg.norm(p[b, low] - p[a, low], axis=1)
    speed = step * fps / np.maximum(b - a, 1)
    return float(native().floor_of_series(p[t, low, 2], speed, fps)) - clearance


def place_camera(cam, armature, floor: float = 0.0) -> None:
    """Puts `cam` (a child of the pivot that follows the pelvis) in front of the body, level,
    at the distance where the picture's height covers VIEW_HEIGHT_PER_RIG_HEIGHT times the
    rig's height."""
    height = rig_height(armature)
    cam.data.sensor_fit = "VERTICAL"  # the vertical field of view is what frames the body
    half_angle = math.atan(cam.data.sensor_height / (2.0 * cam.data.lens))
    distance = VIEW_HEIGHT_PER_RIG_HEIGHT * height / (2.0 * math.tan(half_angle))
    cam.location = (0.0, -distance, floor + CAMERA_HEIGHT_PER_RIG_HEIGHT * height)
    cam.rotation_euler = (math.radians(90), 0.0, 0.0)


def stage(scene, armature, follow_bone: str, floor: float = 0.0):
    """Ground (at height `floor`), light and a camera that follows `follow_bone`
    horizontally, from the front (-Y), framing the whole body (place_camera)."""
    collection = scene.collection
    ground_mesh = bpy.data.meshes.new("DanceLM ground")
    bm = bmesh.new()
    bmesh.ops.create_grid(bm, x_segments=1, y_segments=1, size=20.0)
    bm.to_mesh(ground_mesh)
    bm.free()
    ground = bpy.data.objects.new("DanceLM ground", ground_mesh)
    ground.location.z = floor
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
    place_camera(cam, armature, floor)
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


# The label burnt into the top-left corner of each frame (Blender's stamp): which part of
# the shot the frame is, in a colour of its own, and the scene frame.
PROMPT, GENERATED = "prompt", "generated"
LABEL_COLOURS = {PROMPT: (0.10, 0.30, 0.80, 1.0), GENERATED: (0.10, 0.50, 0.18, 1.0)}


def frame_part(frame: int, prompt, generated) -> str:
    """PROMPT or GENERATED for a scene frame in the (first, last) ranges given, else ''."""
    for part, (first, last) in ((PROMPT, prompt), (GENERATED, generated)):
        if first <= frame <= last:
            return part
    return ""


def enable_labels(scene) -> None:
    """Stamps only the note (the label), in a font sized to the picture."""
    r = scene.render
    r.use_stamp = True
    for name in (
        "date",
        "time",
        "render_time",
        "frame",
        "frame_range",
        "memory",
        "hostname",
        "camera",
        "lens",
        "scene",
        "marker",
        "filename",
        "sequencer_strip",
        "labels",
    ):
        setattr(r, "use_stamp_" + name, False)
    r.use_stamp_note = True
    r.stamp_font_size = max(8, round(r.resolution_y / 18))
    r.stamp_foreground = (1.0, 1.0, 1.0, 1.0)


def set_label(scene, frame: int, part: str) -> None:
    r = scene.render
    r.use_stamp = bool(part)
    if part:
        r.stamp_note_text = f"{part} | frame {frame}"
        r.stamp_background = LABEL_COLOURS[part]


def _has_picture(path: str) -> bool:
    """False for a missing or single-coloured image (what a failed GL context leaves). Only
    the lower two thirds are looked at: the label at the top is there in any case."""
    if not os.path.exists(path):
        return False
    image = bpy.data.images.load(path)
    try:
        import numpy as np

        pixels = np.empty(len(image.pixels), dtype=np.float32)
        image.pixels.foreach_get(pixels)
        rows = pixels.reshape(image.size[1], image.size[0], 4)[
            : image.size[1] * 2 // 3
        ]  # bottom row first
        return float(rows[..., :3].std()) > 1e-3
    finally:
        bpy.data.images.remove(image)


def render_frames(
    scene,
    armature,
    folder: str,
    frames,
    follow_bone: str,
    prompt,
    generated,
    engine: str = "AUTO",
    size=(480, 360),
):
    """Renders the scene frames `frames` of `armature` as PNGs in `folder`, each labelled
    PROMPT or GENERATED by the (first, last) frame ranges `prompt` and `generated`.
    engine: BLENDER_WORKBENCH, CYCLES, or AUTO (Workbench if it renders here, else Cycles).
    Returns (the engine used, {frame: PNG path})."""
    frames = sorted(set(int(f) for f in frames))
    if not frames:
        raise RuntimeError("no frames to render")
    floor = floor_height(scene, armature, range(prompt[0], prompt[1] + 1))
    build_body(armature)
    stage(scene, armature, follow_bone, floor)
    paths = {f: os.path.join(folder, f"frame_{f:05d}.png") for f in frames}

    def render(frame: int) -> None:
        scene.frame_set(frame)
        set_label(scene, frame, frame_part(frame, prompt, generated))
        scene.render.filepath = paths[frame]
        bpy.ops.render.render(write_still=True)

    candidates = ["BLENDER_WORKBENCH", "CYCLES"] if engine == "AUTO" else [engine]
    for engine in candidates:
        configure(scene, engine, *size)
        enable_labels(scene)
        try:
            render(frames[0])
        except RuntimeError:
            continue
        if _has_picture(paths[frames[0]]):
            break
    else:
        raise RuntimeError(f"no engine of {', '.join(candidates)} rendered a picture")
    for frame in frames[1:]:
        render(frame)
    return engine, paths


def require_ffmpeg(what: str) -> None:
    if shutil.which("ffmpeg") is None:
        raise RuntimeError(f"ffmpeg is not installed (needed to make the {what})")


def _ffmpeg(args: list, what: str) -> None:
    require_ffmpeg(what)
    done = subprocess.run(
        ["ffmpeg", "-loglevel", "error", "-y", *args], capture_output=True, text=True
    )
    if done.returncode != 0:
        raise RuntimeError(
            f"ffmpeg failed making the {what}: {done.stderr.strip().splitlines()[-1:]}"
        )


def _numbered_copies(pngs, folder: str, prefix: str) -> str:
    """Links (or copies) `pngs` as folder/prefix_00000.png, ... for ffmpeg's image2 input;
    returns the pattern."""
    os.makedirs(folder, exist_ok=True)
    for i, path in enumerate(pngs):
        target = os.path.join(folder, f"{prefix}_{i:05d}.png")
        try:
            os.link(path, target)
        except OSError:
            shutil.copyfile(path, target)
    return os.path.join(folder, f"{prefix}_%05d.png")


def join_video(pngs, fps: float, out_path: str) -> None:
    """The PNGs, in order, as an H.264 mp4 at `out_path` (written directly: the caller
    passes a temporary name)."""
    with tempfile.TemporaryDirectory(prefix="dancelm-video-") as tmp:
        pattern = _numbered_copies(pngs, tmp, "frame")
        _ffmpeg(
            [
                "-framerate",
                f"{fps:g}",
                "-i",
                pattern,
                "-c:v",
                "libx264",
                "-pix_fmt",
                "yuv420p",
                "-vf",
                "pad=ceil(iw/2)*2:ceil(ih/2)*2",
                "-f",
                "mp4",
                out_path,
            ],
            "preview video",
        )


def sheet_frames(first: int, last: int, tiles: int) -> list:
    """`tiles` frames spread evenly over first..last, both ends included (fewer when the
    range is shorter)."""
    count = min(tiles, last - first + 1)
    if count <= 1:
        return [first]
    return sorted({first + round(k * (last - first) / (count - 1)) for k in range(count)})


def contact_sheet(pngs, grid, out_path: str) -> None:
    """The PNGs, in reading order, tiled `grid` = (columns, rows) on white, as a PNG at
    `out_path` (written directly: the caller passes a temporary name)."""
    columns, rows = grid
    with tempfile.TemporaryDirectory(prefix="dancelm-sheet-") as tmp:
        pattern = _numbered_copies(pngs, tmp, "tile")
        _ffmpeg(
            [
                "-i",
                pattern,
                "-vf",
                f"tile={columns}x{rows}:margin=6:padding=6:color=white",
                "-frames:v",
                "1",
                "-f",
                "image2",
                "-c:v",
                "png",
                out_path,
            ],
            "contact sheet",
        )
