"""Headless batch generation with the DanceLM add-on.

    blender --background scene.blend --python scripts/blender/generate.py -- \\
        --armature NAME --frames N [--controlled J1,J2] [--genre G] [--dancer D] [--music M] \\
        [--seed S] [--variations V] [--prompt-start F] [--prompt-end F] [--model FILE] \\
        [--music-source NONE|SCENE|MARKERS|FILE|TEMPO [--music-bpm B] [--music-first-beat F]
        [--music-beats-file FILE]] \\
        [--rig-preset NAME] --out out.blend [--bvh out.bvh] [--render out.mp4] \\
        [--contact-sheet out.png] [--render-frames DIR] [--report out.json]

With Blender as a Python module (pip's bpy) pass the scene with --scene instead:
    python scripts/blender/generate.py --scene scene.blend --armature NAME --frames N \
        --out out.blend

It runs the operator dancelm.generate_continuation (the add-on installed and enabled in
Blender, else the one in this checkout's addon/ folder), saves the result, and with
--render writes a preview video that renders without a GPU (each frame labelled "prompt" or
"generated"), --contact-sheet a PNG grid of frames spread over the continuation, and
--render-frames keeps the rendered frames as PNGs. Bad arguments or input: one line on
stderr and exit code 2; success prints the written paths and the generation time.

Every output is first written under its temporary name beside its final one
(<name>.part<extension>, output_paths.temporary_name; the other variations' BVH files as
the add-on names them after the first one's) and all are renamed only once every one of
them is complete, so a process killed half-way
leaves no half-written file under a final name. --report writes, last, a JSON summary of
the run (the outputs, the generated range, the generation time) for scripts/batch.py.
"""

from __future__ import annotations

import argparse
import json
import os
import runpy
import shutil
import time

import bpy

# Blender's --python puts no folder on sys.path: the loader beside this file does.
runpy.run_path(os.path.join(os.path.dirname(os.path.abspath(__file__)), "blender_addon.py"))
import blender_addon

from dancelm_tools import cli, output_paths
from dancelm_tools.cli import OneLineParser, positive_int
from dancelm_tools.farm.shot_list import PARAMS, bvh_variation_paths

PROG = "generate.py"


def fail(message: str):
    cli.fail(PROG, message)


def size(text: str):
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT, got '{text}'") from None
    if w < 16 or h < 16:
        raise argparse.ArgumentTypeError(f"render size {w}x{h} is too small")
    return w, h


def grid(text: str):
    try:
        columns, rows = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected COLUMNSxROWS, got '{text}'") from None
    if columns < 1 or rows < 1 or columns * rows > 100:
        raise argparse.ArgumentTypeError(
            f"a grid of {columns}x{rows} frames: expected 1 to 100 tiles"
        )
    return columns, rows


def parse_args(argv):
    p = OneLineParser(prog=PROG, description=__doc__.splitlines()[0])
    p.add_argument("--scene", help="a .blend to open first (when Blender did not open one)")
    p.add_argument("--armature", required=True, help="name of the armature object")
    p.add_argument("--frames", type=positive_int, required=True, help="scene frames to generate")
    p.add_argument(
        "--controlled", default="", help="comma-separated SMPL joints driven by their keys"
    )
    p.add_argument("--genre", default="")
    p.add_argument("--dancer", default="")
    p.add_argument("--music", default="")
    p.add_argument(
        "--music-source",
        default="NONE",
        choices=["NONE", "SCENE", "MARKERS", "FILE", "TEMPO"],
        help="the beats to follow (the Music box): the scene's sound, timeline markers, a "
        "file of beat times, a typed tempo",
    )
    p.add_argument("--music-bpm", type=float, default=120.0, help="TEMPO: beats per minute")
    p.add_argument("--music-first-beat", type=float, default=1.0, help="TEMPO: a beat's frame")
    p.add_argument("--music-beats-file", default="", help="FILE: a file of beat times")
    # Seed and variations default as the add-on's (core/params), the files' names need them.
    p.add_argument("--seed", type=int, default=PARAMS["seed"].default)
    p.add_argument("--variations", type=positive_int, default=PARAMS["variations"].default)
    # Sampling: the add-on's defaults (its core/params) unless given.
    p.add_argument("--temperature", type=float)
    p.add_argument("--top-p", type=float)
    p.add_argument("--top-k", type=int)
    p.add_argument("--guidance", type=float)
    p.add_argument(
        "--feet-on-floor",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="the contact step (models with contact channels; default: on)",
    )
    p.add_argument(
        "--prompt-start", type=int, help="first prompt frame (default: the scene's start)"
    )
    p.add_argument("--prompt-end", type=int, help="last prompt frame (default: the scene's end)")
    p.add_argument(
        "--model", default="", help="model file (default: preference, else the bundled model)"
    )
    p.add_argument(
        "--rig-preset",
        default="",
        help="rig mapping preset (default: detected from the bone names)",
    )
    p.add_argument("--threads", type=int, default=0, help="sampler threads (0: all cores)")
    p.add_argument("--out", required=True, help="the .blend to write")
    p.add_argument("--bvh", help="also write the generated motion (SMPL space) as BVH")
    p.add_argument("--render", help="also render a preview video (.mp4)")
    p.add_argument(
        "--render-engine",
        choices=("AUTO", "BLENDER_WORKBENCH", "CYCLES"),
        default="AUTO",
        help="AUTO: Workbench where it renders (software OpenGL is enough), else Cycles on the CPU",
    )
    p.add_argument(
        "--render-size", type=size, default=(480, 360), help="WIDTHxHEIGHT (default 480x360)"
    )
    p.add_argument(
        "--render-from", type=int, help="first rendered frame (default: the prompt's start)"
    )
    p.add_argument(
        "--contact-sheet", help="also write a PNG grid of frames spread over the continuation"
    )
    p.add_argument(
        "--contact-sheet-grid", type=grid, default=(4, 3), help="COLUMNSxROWS (default 4x3)"
    )
    p.add_argument(
        "--render-frames",
        help="also keep the rendered frames as PNGs in this folder "
        "(frame_NNNNN.png, by scene frame)",
    )
    p.add_argument("--report", help="write a JSON summary of the run here, after every output")
    args = p.parse_args(argv)
    # Every output by its rule before any work (a file's folder takes new files, its name is
    # not a folder), every variation's BVH included.
    outputs = [
        ("--out", args.out),
        ("--render", args.render),
        ("--contact-sheet", args.contact_sheet),
        ("--report", args.report),
    ]
    if args.bvh is not None:
        outputs += [("--bvh", p) for p in bvh_variation_paths(args.bvh, args.variations)]
    try:
        for flag, path in outputs:
            if path is not None:
                output_paths.check_output_file(path, flag)
        if args.render_frames is not None and os.path.isdir(args.render_frames):
            output_paths.check_run_folder(args.render_frames, "--render-frames")
    except ValueError as e:
        fail(str(e))
    if not args.out.endswith(".blend"):
        fail(f"--out must name a .blend file, got '{args.out}'")
    if args.scene is not None and not os.path.isfile(args.scene):
        fail(f"--scene: no such file '{args.scene}'")
    if args.render_frames is not None and not os.path.isdir(args.render_frames):
        fail(f"--render-frames: the folder '{os.path.abspath(args.render_frames)}' does not exist")
    if args.contact_sheet is not None and not args.contact_sheet.lower().endswith(".png"):
        fail(f"--contact-sheet must name a .png file, got '{args.contact_sheet}'")
    for flag, path in (("--render", args.render), ("--contact-sheet", args.contact_sheet)):
        if path and shutil.which("ffmpeg") is None:  # before generating, not after
            fail(f"{flag}: ffmpeg is not installed (needed to join the preview frames)")
    return args


class PendingFiles:
    """Outputs written under temporary names, renamed to their final names together once
    all are complete (commit), or removed (discard) when the run fails."""

    def __init__(self):
        self.pairs = []  # (temporary, final)

    def add(self, final: str, temporary: str = "") -> str:
        """The temporary name of `final` (default: output_paths.temporary_name's)."""
        temporary = temporary or output_paths.temporary_name(final)
        self.pairs.append((temporary, final))
        return temporary

    def commit(self) -> None:
        for temporary, final in self.pairs:
            os.replace(temporary, final)

    def discard(self) -> None:
        for temporary, _ in self.pairs:
            if os.path.exists(temporary):
                os.remove(temporary)


def ensure_addon():
    """The add-on's package, enabled: as installed in Blender, else from this checkout."""
    return blender_addon.ensure_addon()


def main(argv) -> int:
    args = parse_args(argv)
    if args.scene:
        bpy.ops.wm.open_mainfile(filepath=os.path.abspath(args.scene))
    addon = ensure_addon()
    scene = bpy.context.scene
    obj = bpy.data.objects.get(args.armature)
    if obj is None or obj.type != "ARMATURE":
        armatures = [o.name for o in bpy.data.objects if o.type == "ARMATURE"]
        fail(
            f"--armature: no armature named '{args.armature}' in the scene "
            f"(armatures: {', '.join(armatures) or 'none'})"
        )

    pending = PendingFiles()
    try:
        return generate(args, addon, scene, obj, pending)
    finally:
        pending.discard()  # after a commit there is nothing left to remove


def generate(args, addon, scene, obj, pending: PendingFiles) -> int:
    out = os.path.abspath(args.out)
    variation_paths = addon.variation_files.variation_paths  # the add-on's naming of the files
    bvh_files = variation_paths(os.path.abspath(args.bvh), args.variations) if args.bvh else []
    # The add-on names the other variations' files after the first one's, so the first
    # temporary name decides the others.
    bvh_partial = variation_paths(pending.add(bvh_files[0]), args.variations) if args.bvh else []
    for final, temporary in list(zip(bvh_files, bvh_partial))[1:]:
        pending.add(final, temporary)
    props = dict(
        armature=args.armature,
        frames=args.frames,
        controlled=args.controlled,
        genre=args.genre,
        dancer=args.dancer,
        music=args.music,
        music_source=args.music_source,
        music_bpm=args.music_bpm,
        music_first_beat=args.music_first_beat,
        music_beats_file=args.music_beats_file,
        seed=args.seed,
        variations=args.variations,
        temperature=args.temperature,
        top_p=args.top_p,
        top_k=args.top_k,
        guidance=args.guidance,
        feet_on_floor=args.feet_on_floor,
        model_path=os.path.abspath(args.model) if args.model else "",
        threads=args.threads,
        bvh_out=bvh_partial[0] if bvh_files else "",
        rig_preset=args.rig_preset,
    )
    props = {k: v for k, v in props.items() if v is not None}  # sampling not given: the add-on's
    if args.prompt_start is not None:
        props["prompt_start"] = args.prompt_start
    if args.prompt_end is not None:
        props["prompt_end"] = args.prompt_end
    t0 = time.perf_counter()
    try:
        result = bpy.ops.dancelm.generate_continuation(**props)
    except RuntimeError as e:
        fail(str(e).replace("Error: ", "", 1).strip().splitlines()[0])
    if result != {"FINISHED"}:
        fail(f"generation did not finish ({', '.join(result)})")
    wall = time.perf_counter() - t0
    action = obj.animation_data.action
    info = action.get("dancelm", {})
    gen_start, gen_end = tuple(info["generated"])
    seconds = float(info.get("seconds", wall))

    bpy.ops.wm.save_as_mainfile(filepath=pending.add(out), copy=True)
    written = [f"{out} (action '{action.name}', frames {gen_start}-{gen_end})"] + bvh_files
    engine, rendered = None, ""
    if args.render or args.contact_sheet or args.render_frames:
        t1 = time.perf_counter()
        try:
            engine, lines, count = render_previews(args, addon, scene, obj, info, pending)
        except RuntimeError as e:
            flag = (
                "--render"
                if args.render
                else "--contact-sheet"
                if args.contact_sheet
                else "--render-frames"
            )
            fail(f"{flag}: {e}")
        written += lines
        rendered = (
            f"generate.py: rendered {count} frames with {engine} "
            f"in {time.perf_counter() - t1:.1f} s"
        )
    pending.commit()
    for line in written:
        print(f"generate.py: wrote {line}")
    if rendered:
        print(rendered)
    print(
        f"generate.py: generation took {seconds:.2f} s for {args.frames} frames "
        f"x {args.variations} variation(s)"
    )
    if args.report:
        write_report(
            os.path.abspath(args.report),
            {
                "scene": bpy.data.filepath,
                "armature": obj.name,
                "action": action.name,
                "prompt": list(info["prompt"]),
                "generated": [gen_start, gen_end],
                "frames": args.frames,
                "variations": args.variations,
                "seed": args.seed,
                "seconds": seconds,
                "outputs": [out]
                + bvh_files
                + [os.path.abspath(f) for f in (args.render, args.contact_sheet) if f],
                "preview_engine": engine,
                "blender": bpy.app.version_string,
            },
        )
    return 0


def render_previews(args, addon, scene, obj, info, pending: PendingFiles):
    """Renders what --render, --contact-sheet and --render-frames ask for, each frame once,
    under temporary names in `pending`. Returns (the engine used, a line per output, the
    number of frames rendered)."""
    import tempfile

    preview = addon.preview
    prompt, generated = (
        tuple(int(f) for f in info["prompt"]),
        tuple(int(f) for f in info["generated"]),
    )
    first = args.render_from if args.render_from is not None else prompt[0]
    video_frames = (
        list(range(first, generated[1] + 1)) if (args.render or args.render_frames) else []
    )
    columns, rows = args.contact_sheet_grid
    sheet = (
        preview.sheet_frames(generated[0], generated[1], columns * rows)
        if args.contact_sheet
        else []
    )
    mapping = addon.mapping_store.mapping_for_object(obj)  # the mapping generation used
    lines = []
    with tempfile.TemporaryDirectory(prefix="dancelm-preview-") as tmp:
        engine, pngs = preview.render_frames(
            scene,
            obj,
            tmp,
            video_frames + sheet,
            mapping.bones["pelvis"],
            prompt,
            generated,
            args.render_engine,
            args.render_size,
        )
        if args.render:
            video = os.path.abspath(args.render)
            preview.join_video(
                [pngs[f] for f in video_frames],
                scene.render.fps / scene.render.fps_base,
                pending.add(video),
            )
            lines.append(f"{video} ({len(video_frames)} frames, {first}-{generated[1]})")
        if args.contact_sheet:
            path = os.path.abspath(args.contact_sheet)
            preview.contact_sheet([pngs[f] for f in sheet], (columns, rows), pending.add(path))
            lines.append(f"{path} ({columns}x{rows} grid, frames {', '.join(map(str, sheet))})")
        if args.render_frames:
            folder = os.path.abspath(args.render_frames)
            for f in video_frames:
                shutil.copyfile(
                    pngs[f], pending.add(os.path.join(folder, os.path.basename(pngs[f])))
                )
            lines.append(
                f"{folder}/frame_NNNNN.png ({len(video_frames)} PNGs, {first}-{generated[1]})"
            )
    return engine, lines, len(pngs)


def write_report(path: str, report: dict) -> None:
    with output_paths.write_via_temporary(path) as partial, open(partial, "w") as f:
        json.dump(report, f, indent=1)


if __name__ == "__main__":
    blender_addon.run_script(main)
