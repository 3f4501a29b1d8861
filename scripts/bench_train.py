"""Measures training-step speed on this machine: tokens/s, frames/s and the model FLOPs
utilisation (model FLOPs per second against a matrix-product rate measured in the same run,
with torch on the same threads), for either architecture and the options train.py offers.

    bench_train.py --config demo|frame-demo|... [--batch 8] [--steps 6] [--threads N]
                   [--settings eager,eager-bf16,compile,compile-bf16] [--set KEY=VALUE]

Each setting runs a few optimizer steps on random tokens (the flat GPT) or random frames
(the frame model) after one warm-up step (compilation happens there and is reported
separately as first_step_s). Model FLOPs are counted as in nanoGPT's estimate_mfu: 6 per
parameter per position trained (forward and backward), plus the attention's 12 x layers x
width x positions attended; for the frame model, the temporal transformer per frame and the
channel decoder and heads per channel. The matrix-product rate is the best of several
1024 x 1024 fp32 products (the size where this CPU's BLAS is at its best; small products
run far slower, which is what limits the frame model's decoder). Run it under
`LD_PRELOAD=/usr/lib/x86_64-linux-gnu/libjemalloc.so.2` to measure the allocator too.
"""

from __future__ import annotations

import argparse
import sys

from dancelm_tools.bench.training import run
from dancelm_tools.frame_model import FRAME_CONFIGS
from dancelm_tools.model import CONFIGS


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", choices=sorted(CONFIGS) + sorted(FRAME_CONFIGS), default="demo")
    p.add_argument("--batch", type=int, default=8)
    p.add_argument("--steps", type=int, default=6)
    p.add_argument("--threads", type=int, default=0)
    p.add_argument("--settings", default="eager,eager-bf16,compile,compile-bf16")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a config field, as train.py --set",
    )
    args = p.parse_args(argv)
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
