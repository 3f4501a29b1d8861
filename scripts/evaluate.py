"""Evaluates a dance model on a corpus split: bits/frame beside baselines, quantization
error, and statistics, plausibility and genre steering of generated motion against the data.

    evaluate.py MODEL CORPUS [--split val] [--json] [--out PREFIX] [--threads N]
                [--gen-seconds 20] [--gen-variations 2] [--long-seconds 60]
                [--window-seconds 4] [--steer-group genre] [--steer-values a,b,...]
                [--plausibility-frames 240] [--plausibility-seeds 3] [--prompt-seconds 2]
                [--real-prompts 2] [--demo-genre G] [--first-joints a,b,...]
                [--no-plausibility] [--no-generate] [--seed 0]

Any model file: a flat GPT or a frame-level model (scripts/dancelm_tools/frame_model.py).
- Bits/frame of the split's clips under the model (PyTorch, with the native scorer's sliding
  windows: scoring.sequence_token_bits, which dispatches on the architecture; identical to
  `dancelm score` on the same tokens), with each clip's conditioning tokens and with all of
  them `none`; total, per joint, and the separator's share (a flat GPT pays for separators
  with its full softmax; a frame model and the baselines know the grammar and pay nothing).
- Controlled-first (scripts/dancelm_tools/controlled_first.py): bits/frame of the channels that
  are not --first-joints' (default the demo's arms) in the canonical channel order and with
  those joints' channels first (the order of native Model.score(first_joints=...) and `dancelm
  score --first`; frame models only), on the same tokens.
- Baselines on the same tokens and frames: uniform (channels x log2 bins); per-channel marginal
  histogram fitted on train (add-1/2); smoothed previous-frame model: each channel's bin given
  the previous frame's bin, counts from train smoothed towards the channel's histogram of bin
  changes, the smoothing weight picked from a grid by the split's own score (which can only
  flatter the baseline); linear: the ridge autoregressive model with a discretised Laplace
  residual of scripts/dancelm_tools/linear_baseline.py, fitted on all train clips (`linear`)
  and, per scored clip, on the train clips of its own genre (`linear_same_genre`), its penalty
  picked on held-out train frames only.
- Quantization error of the split (degrees, from the corpus index).
- Generation with the native sampler (dancelm_native.Model): one long unconditioned dance
  of --long-seconds whose joint speeds are checked per third against the data; per
  steering value (--steer-group, default genre; --steer-values, default every value with
  train clips) --gen-variations dances of --gen-seconds. Statistics against the split's
  data: mean joint angular speed ratio, freeze ratio, foot skating, jitter.
- Plausibility (scripts/dancelm_tools/plausibility.py): floating, sinking, knee flexion, foot
  skating, joint speed and freezing of the demo's arms-only case and of real prompts of the
  split, --plausibility-seeds variations of --plausibility-frames frames each, and of the long
  dance.
- Genre steering (scripts/dancelm_tools/genre_steering.py): a classifier fitted on real train
  windows labels the generated windows of each value (chance = 1/values); its accuracy on real
  held-out windows (the split's, and cross-validated on train) says how far to trust it.

Writes PREFIX.json and PREFIX.png (PREFIX defaults to MODEL without its suffix + "_eval").
docs/TRAINING.md section 3 says how each figure is computed and how long each part takes.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

from threadpoolctl import threadpool_limits

import dancelm_native
from dancelm_tools.corpus import DataError
from dancelm_tools.evaluation import evaluate, summary_lines, write_results
from dancelm_tools.plausibility import ARM_JOINTS


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        description=__doc__.splitlines()[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="\n".join(__doc__.splitlines()[1:]),
    )
    p.add_argument("model")
    p.add_argument("corpus")
    p.add_argument("--split", default="val", choices=["train", "val", "test"])
    p.add_argument("--json", action="store_true", help="print the result as JSON on stdout")
    p.add_argument("--out", help="prefix of the .json and .png written")
    p.add_argument("--gen-seconds", type=float, default=20.0)
    p.add_argument("--gen-variations", type=int, default=2)
    p.add_argument("--long-seconds", type=float, default=60.0)
    p.add_argument("--window-seconds", type=float, default=4.0, help="window of the genre features")
    p.add_argument(
        "--steer-group", default="genre", help="conditioning group whose steering is tested"
    )
    p.add_argument(
        "--steer-values", help="comma-separated values to test (default: all with train clips)"
    )
    p.add_argument(
        "--plausibility-frames",
        type=int,
        default=240,
        help="frames generated per plausibility case and seed",
    )
    p.add_argument(
        "--plausibility-seeds",
        type=int,
        default=3,
        help="variations (seeded per variation) per plausibility case",
    )
    p.add_argument(
        "--prompt-seconds",
        type=float,
        default=2.0,
        help="prompt length of the plausibility cases (the demo's: 60 frames)",
    )
    p.add_argument(
        "--real-prompts",
        type=int,
        default=-1,
        help="clips of the split whose middle prompts the real-prompt case (genres in turn; "
        "default -1: one per genre of the split)",
    )
    p.add_argument(
        "--guidance",
        help="comma-separated guidance scales at which generation, steering, plausibility, "
        "FID_k and beats are measured (default: 1 and the model's recommended one)",
    )
    p.add_argument(
        "--beat-tempi",
        default="80,91,102,113,124,135",
        help="comma-separated tempi (BPM) of the beat runs, one generation each",
    )
    p.add_argument("--beat-seconds", type=float, default=12.0, help="length of each beat run")
    p.add_argument("--beat-seeds", type=int, default=3, help="variations per beat run")
    p.add_argument("--no-beats", action="store_true", help="leave out the beat measurements")
    p.add_argument(
        "--fid-seconds", type=float, default=4.0, help="window of the FID_k kinetic features"
    )
    p.add_argument(
        "--aist-manifest",
        help="AIST++ manifest for the sBM/sFM split of bits/frame (default: the corpus's own)",
    )
    p.add_argument(
        "--demo-genre", help="genre of the demo case (default: the first one, as demo.sh picks)"
    )
    p.add_argument(
        "--first-joints",
        default=",".join(ARM_JOINTS),
        help="comma-separated controlled joints ('root' too) of the controlled-"
        "first measurement (default: the demo's arms)",
    )
    p.add_argument("--no-plausibility", action="store_true")
    p.add_argument("--no-generate", action="store_true")
    # The sampling settings' defaults are the native table's.
    sampling = {s["name"]: s["default"] for s in dancelm_native.SAMPLING_SETTINGS}
    p.add_argument("--temperature", type=float, default=sampling["temperature"])
    p.add_argument("--top-p", type=float, default=sampling["top_p"])
    p.add_argument("--seed", type=int, default=sampling["seed"])
    p.add_argument("--threads", type=int, default=0)
    args = p.parse_args(argv)
    try:
        args.beat_tempi = [float(v) for v in args.beat_tempi.split(",") if v.strip()]
    except ValueError:
        p.error(f"--beat-tempi {args.beat_tempi}: expected numbers separated by commas")
    if any(not 0 < t <= 400 for t in args.beat_tempi):
        p.error("--beat-tempi: each tempo must be above 0 and at most 400 BPM")

    def log(s):
        print(s, file=sys.stderr)

    try:
        # numpy's BLAS on one thread: its products here are small, and where the cores are
        # busy its spinning threads made the baselines 5x slower (421 s against 89 s).
        with threadpool_limits(limits=1, user_api="blas"):
            r = evaluate(args.model, args.corpus, args.split, args, log)
    except (DataError, ValueError, OSError) as e:
        print(f"evaluate: {e}", file=sys.stderr)
        return 2
    prefix = args.out or os.path.splitext(args.model)[0] + "_eval"
    write_results(r, prefix)
    if args.json:
        print(json.dumps(r))
    else:
        print("\n".join(summary_lines(r)))
    log(f"wrote {prefix}.json and {prefix}.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
