"""The plausibility figures (dancelm_tools.plausibility, the one floor and contact rules) of
real takes and of a model's continuations of them, per genre, without a corpus:

    python scripts/plausibility_baseline.py [--model addon/dancelm/models/demo.safetensors] \\
        [--seeds 3] [--prompt-seconds 2] [--seconds 8] [--threads 1] [--json out.json] \\
        [--no-feet-on-floor]

Data: the validation takes (CMU 60_13 and 61_13, the demo corpus's; AIST++'s 20 `val` takes
of aistpp_manifest.tsv), at 30 fps, cut into pieces of prompt + continuation as evaluate.py
does. Model (with --model): for each take, the prompt ending at its middle, `--seeds`
variations of `--seconds`, conditioned on the take's genre when the model knows it (else
none), and one dance of 60 s without a prompt; their figures from the written motion. The
sampler's contact step (feet_on_floor) is its default, on for models with contact channels;
--no-feet-on-floor measures without it.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import sys

import dancelm_native as dn
from dancelm_tools.motion_readers import read_amass_npz
from dancelm_tools.output_paths import write_via_temporary
from dancelm_tools.plausibility import (
    FIGURE_KEYS,
    data_figures,
    motion_figures,
    summarise,
    unprompted_floor,
)

DATA = os.environ.get(
    "DANCELM_SHARED_DATA",
    os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "shared", "data"),
)
CMU_VAL = {"60_13_scaled.bvh": "salsa", "61_13_scaled.bvh": "salsa"}


def val_takes() -> list[tuple[str, str, object]]:
    """(name, genre, Clip at 30 fps) of every validation take found."""
    out = []
    for name, genre in CMU_VAL.items():
        path = os.path.join(DATA, "cmu", name)
        if os.path.exists(path):
            out.append((name, f"cmu_{genre}", dn.read_bvh(path).resample(30.0)))
    manifest = os.path.join(DATA, "aistpp_manifest.tsv")
    if os.path.exists(manifest):
        with open(manifest, encoding="utf-8") as f:
            for row in csv.DictReader(f, delimiter="\t"):
                if row["split"] == "val":
                    clip = read_amass_npz(os.path.join(DATA, "aistpp", row["file"]))
                    out.append((row["file"], f"aist_{row['genre_name']}", clip))
    return out


def _short(s: dict) -> dict:
    return {k: round(s[k], 4) if isinstance(s[k], float) else s[k] for k in FIGURE_KEYS}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="plausibility_baseline.py")
    p.add_argument("--model")
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--prompt-seconds", type=float, default=2.0)
    p.add_argument("--seconds", type=float, default=8.0)
    p.add_argument("--long-seconds", type=float, default=60.0)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--json")
    p.add_argument("--no-feet-on-floor", action="store_true", help="without the contact step")
    args = p.parse_args(argv)
    feet = {"feet_on_floor": False} if args.no_feet_on_floor else {}
    takes = val_takes()
    if not takes:
        raise SystemExit(f"plausibility_baseline.py: no validation takes under {DATA}")
    prompt_frames = int(round(args.prompt_seconds * 30))
    frames = int(round(args.seconds * 30))
    names = dn.smpl_joint_names()
    joints = [names.index(j) for j in dn.Tokenizer().joints]  # the default spec's 13 joints
    out: dict = {"prompt_frames": prompt_frames, "frames": frames, "data": {}, "model": {}}
    out["feet_on_floor"] = not args.no_feet_on_floor
    by_genre: dict[str, list] = {}
    for _name, genre, clip in takes:
        by_genre.setdefault(genre, []).append(clip)
    for genre, clips in sorted(by_genre.items()):
        out["data"][genre] = _short(data_figures(clips, prompt_frames, frames, joints))
        print(genre, "data", out["data"][genre], flush=True)
    if args.model:
        model = dn.Model.load(args.model)
        tok = model.tokenizer
        genres = tok.conditions.get("genre", [])
        kept = [names.index(j) for j in tok.joints]
        raws_by_genre: dict[str, list] = {}
        for name, genre, clip in takes:
            end = max(prompt_frames, clip.frames // 2)
            prompt = clip.slice(end - prompt_frames, end)
            value = genre.split("_", 1)[1]
            conditions = {"genre": value} if value in genres else {}
            clips = model.generate(
                frames,
                conditions,
                prompt=prompt,
                seed=0,
                variations=args.seeds,
                threads=args.threads,
                **feet,
            )
            floor = dn.clip_floor(prompt)
            before = prompt.joint_positions()[-1]
            raws = [motion_figures(c, floor, kept, before=before) for c in clips]
            raws_by_genre.setdefault(genre, []).extend(raws)
            print(name, "model", _short(summarise(raws)), flush=True)
        for genre, raws in sorted(raws_by_genre.items()):
            out["model"][genre] = _short(summarise(raws))
        n_long = int(round(args.long_seconds * 30))
        long_clip = model.generate(n_long, {}, seed=0, threads=args.threads, **feet)[0]
        out["model"]["unprompted_60s"] = _short(
            summarise([motion_figures(long_clip, unprompted_floor(tok, long_clip), kept)])
        )
        print("unprompted", out["model"]["unprompted_60s"], flush=True)
    if args.json:
        with write_via_temporary(args.json) as tmp, open(tmp, "w", encoding="utf-8") as f:
            json.dump(out, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
