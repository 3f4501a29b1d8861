"""Speed of the native sampler against the PyTorch reference decoding (KV cache), on the
same weights and the same thread count, at batch 1 and 4: tokens/s and frames/s for
sampling and for prefill, peak memory, and the native decoding rate as a fraction of the
memory-bandwidth bound measured in the same run (weight bytes read per decoding step
divided by a large-copy bandwidth). Prints one JSON line per case, then a summary line.

    bench_sampler.py [--config demo|paper] [--json] [--threads N] [--frames F]
                     [--repeats R] [--bf16]

Each case runs in a fresh process so that its peak memory is its own, and times R runs of
sampling and of prefill, reporting the median. Besides wall-clock rates it reports the
rates per CPU-second of the process (cpu_* fields): on a machine shared with other work
the wall clock also counts the time other programs held the cores. --bf16 adds the
native sampler with bf16 weights (an option; fp32 is the reference), whose bandwidth
bound counts its own (halved) weight bytes. This is a figure-printing script, not a
timed test.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

from dancelm_tools.bench.sampler import run, worker


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--config",
        choices=["tiny", "demo", "paper", "frame-tiny", "frame-demo", "frame-paper"],
        default="demo",
        help="flat sizes; frame-* runs bench_frame_sampler.py (frame model against "
        "the flat one of the same size)",
    )
    p.add_argument("--json", action="store_true", help="JSON lines only (no table)")
    p.add_argument("--threads", type=int, default=os.cpu_count())
    p.add_argument("--frames", type=int, default=12, help="frames sampled per case")
    p.add_argument("--prefill-tokens", type=int, default=1024)
    p.add_argument("--repeats", type=int, default=3, help="timed runs per case (median)")
    p.add_argument("--bf16", action="store_true", help="also native with bf16 weights")
    p.add_argument(
        "--worker",
        dest="impl",
        choices=["native", "native-bf16", "pytorch"],
        help=argparse.SUPPRESS,
    )
    p.add_argument("--model", help=argparse.SUPPRESS)
    p.add_argument("--batch", type=int, default=1, help=argparse.SUPPRESS)
    args, rest = p.parse_known_args(argv)
    if args.config.startswith("frame-"):
        import bench_frame_sampler  # the command beside this one

        return bench_frame_sampler.main(
            [
                "--config",
                args.config,
                "--threads",
                str(args.threads),
                "--repeats",
                str(args.repeats),
            ]
            + rest
        )
    if rest:
        p.error(f"unrecognized arguments: {' '.join(rest)}")
    if args.impl:
        print(json.dumps(worker(args)))
        return 0
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
