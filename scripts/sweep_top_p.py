"""How top-p truncation trades the model's jitter against its energy (a benchmark: it prints
figures, it asserts nothing):

    sweep_top_p.py MODEL [--top-p 1,0.99,0.95,0.9] [--genre lock] [--seconds 10]
                   [--variations 8] [--takes 6] [--aist-manifest PATH] [--json]

For each top-p value, the joint angular speed (plausibility.py's measure, deg/s, mean over
frames and the generated joints) of
- unprompted generations of the genre: per variation, so that the share that falls into
  fast jitter shows (a free-running sample that draws a far-tail bin can leave the motion
  the model knows and not come back);
- continuations of the manifest's AIST++ `val` takes (a 2 s prompt from 4 s in, its genre),
  as a ratio to the same take's real continuation.
The contact step is off, guidance is the model's recommended one, temperature 1.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import sys

import numpy as np

import dancelm_native as dn
from dancelm_tools.motion_readers import read_amass_npz
from dancelm_tools.plausibility import _generated_joints, motion_figures, summarise

FPS = 30


def angular_speed(clips: list, joints: list[int]) -> list[float]:
    return [summarise([motion_figures(c, 0.0, joints)])["angular_speed_deg_s"] for c in clips]


def val_takes(manifest: str, count: int, min_frames: int) -> list[dict]:
    with open(manifest, newline="", encoding="utf-8") as f:
        rows = [r for r in csv.DictReader(f, delimiter="\t") if r["split"] == "val"]
    return [r for r in rows if int(r["frames"]) >= min_frames][:count]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("model")
    p.add_argument("--top-p", default="1,0.99,0.95,0.9")
    p.add_argument("--genre", default="lock")
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--variations", type=int, default=8)
    p.add_argument("--takes", type=int, default=6)
    default_manifest = os.path.join(
        os.path.dirname(__file__), "..", "..", "shared", "data", "aistpp_manifest.tsv"
    )
    p.add_argument("--aist-manifest", default=default_manifest)
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    values = [float(v) for v in args.top_p.split(",") if v.strip()]
    model = dn.Model.load(args.model)
    tok = model.tokenizer
    genres = list(tok.conditions["genre"])
    genre = dn.resolve_condition_value("genre", args.genre, genres)
    joints = _generated_joints(tok, [])
    frames = int(round(args.seconds * FPS))
    takes = []
    if os.path.isfile(args.aist_manifest):
        folder = os.path.join(os.path.dirname(args.aist_manifest), "aistpp")
        for r in val_takes(args.aist_manifest, args.takes, 180 + frames):
            clip = read_amass_npz(os.path.join(folder, r["file"])).resample(FPS)
            value = dn.resolve_condition_value("genre", r["genre"], genres)
            takes.append((r["file"], clip.slice(120, 180), clip.slice(180, 180 + frames), value))
    else:
        print(f"sweep_top_p: no {args.aist_manifest}: unprompted only", file=sys.stderr)
    real = [angular_speed([cont], joints)[0] for _, _, cont, _ in takes]

    out = {"model": args.model, "genre": genre, "frames": frames, "takes": [t[0] for t in takes]}
    out["real_deg_s"] = real
    out["runs"] = []
    for top_p in values:
        free = model.generate(
            frames,
            {"genre": genre},
            seed=0,
            variations=args.variations,
            top_p=top_p,
            feet_on_floor=False,
        )
        ratios = []
        for (_, prompt, _, value), speed in zip(takes, real):
            clips = model.generate(
                frames,
                {"genre": value},
                prompt=prompt,
                seed=1,
                variations=2,
                top_p=top_p,
                feet_on_floor=False,
            )
            ratios.append(float(np.mean(angular_speed(clips, joints)) / speed))
        out["runs"].append(
            {
                "top_p": top_p,
                "unprompted_deg_s": angular_speed(free, joints),
                "prompted_ratio": ratios,
            }
        )
    if args.json:
        print(json.dumps(out))
        return 0
    print(
        f"{args.model}: {frames} frames, genre {genre}; real continuations "
        f"{', '.join(f'{s:.0f}' for s in real)} deg/s"
    )
    print("top-p  unprompted deg/s per variation (median)   prompted / real per take (median)")
    for r in out["runs"]:
        u, q = r["unprompted_deg_s"], r["prompted_ratio"]
        print(
            f"{r['top_p']:<6} {' '.join(f'{x:.0f}' for x in u)} ({np.median(u):.0f})   "
            + (f"{' '.join(f'{x:.2f}' for x in q)} ({np.median(q):.2f})" if q else "-")
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
