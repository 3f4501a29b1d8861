"""The demo's prompt take, made ready for Blender (scripts/demo.sh runs it):

    demo_prompt.py MODEL TAKE --bvh-out PROMPT.bvh --start 4 [--fps 30]

TAKE is a BVH file, or an AIST++/AMASS npz (read by the AMASS reader and written as BVH on
the SMPL skeleton, so the demo's scene reads every take the same way). Prints one JSON line:
`bvh` (the file the scene reads), `genre` (the take's genre from a `*_manifest.tsv` in the
folder above the take, resolved to the model's value: AIST++'s `gHO` is `house`; else the
model's first genre that is not `none`), and, for a take whose manifest gives its tempo,
`bpm` and `first_beat_frame`: the first beat at or after the prompt's first frame (scene
frame 1 = `--start` seconds into the take), phase from the take's kinematic beats
(scripts/dancelm_tools/kinematic_beats.py, the estimator the corpus uses), or no beat when
the take does not fit its grid.
"""

from __future__ import annotations

import argparse
import csv
import glob
import json
import math
import os
import sys

import dancelm_native as dn
from dancelm_tools import kinematic_beats
from dancelm_tools.motion_readers import MotionFileError, read_amass_npz


def manifest_row(take: str) -> dict:
    """The take's row of a `*_manifest.tsv` in the folder above the take's ({} if none)."""
    above = os.path.dirname(os.path.dirname(os.path.abspath(take)))
    for manifest in sorted(glob.glob(os.path.join(above, "*_manifest.tsv"))):
        with open(manifest, newline="", encoding="utf-8") as f:
            for row in csv.DictReader(f, delimiter="\t"):
                if row.get("file") == os.path.basename(take):
                    return row
    return {}


def model_genre(model, typed: str) -> str:
    genres = list(model.tokenizer.conditions.get("genre", []))
    value = dn.resolve_condition_value("genre", typed, genres) if typed else ""
    if value in genres and value != "none":
        return value
    return next((g for g in genres if g != "none"), "none")


def first_beat_frame(clip, bpm: float, start_s: float) -> float | None:
    """Scene frame (frame 1 = start_s into the take) of the first beat at or after start_s."""
    beats = kinematic_beats.take_beats(clip.joint_positions(), clip.fps, bpm)
    if not beats.has_beat:
        return None
    period = 60.0 / bpm
    k = math.ceil((start_s - beats.first_beat_s) / period - 1e-9)
    return 1.0 + (beats.first_beat_s + k * period - start_s) * clip.fps


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="demo_prompt.py")
    p.add_argument("model")
    p.add_argument("take")
    p.add_argument("--bvh-out", required=True, help="where an npz take is written as BVH")
    p.add_argument("--start", type=float, default=4.0, help="seconds into the take of frame 1")
    p.add_argument("--fps", type=float, default=30.0)
    args = p.parse_args(argv)
    try:
        model = dn.Model.load(args.model)
        if args.take.endswith(".npz"):
            clip = read_amass_npz(args.take).resample(args.fps)
            dn.write_bvh(clip, args.bvh_out)
            bvh = args.bvh_out
        else:
            clip = dn.read_bvh(args.take).resample(args.fps)
            bvh = args.take
    except (ValueError, MotionFileError) as e:
        print(f"demo_prompt.py: {e}", file=sys.stderr)
        return 2
    row = manifest_row(args.take)
    out = {"bvh": bvh, "genre": model_genre(model, row.get("genre", ""))}
    if row.get("bpm"):
        bpm = float(row["bpm"])
        frame = first_beat_frame(clip, bpm, args.start)
        if frame is not None:
            out.update(bpm=bpm, first_beat_frame=round(frame, 2))
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
