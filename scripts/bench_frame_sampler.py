"""Speed of the native frame-level model against the flat GPT of about the same parameter
count, in the same run and on the same threads: generated frames/s at batch 1 and 4,
prefill frames/s (the prompt through the temporal transformer), the cost of a window slide
(the refill of the kept frames), scoring frames/s, peak memory. Prints one JSON line per
case, then a summary line with the speed targets (TARGETS in dancelm_tools/bench/
frame_sampler.py) and whether they are met. Each case runs in a fresh process and reports
the median of --repeats runs (wall clock, and per CPU-second of the process).

    bench_frame_sampler.py [--config frame-demo|frame-paper|frame-tiny] [--threads 1]
                           [--frames 240] [--flat-frames 12] [--repeats 3] [--json]
                           [--model FILE]

Without --model the weights are random (make_model.py): speed does not depend on them.
`scripts/bench_sampler.py --config frame-demo` runs this script.

    bench_frame_sampler.py --scaling [--model FILE] [--frames 300] [--variations 1,4,16,64]
                           [--thread-counts 1,2] [--repeats 3]

measures instead how the throughput grows with the variations and the threads, beside the
FLOP ceiling of the same run (dancelm_tools/bench/frame_scaling.py says how); the model
defaults to the bundled addon/dancelm/models/demo.safetensors.
"""

from __future__ import annotations

import argparse
import json
import sys

from dancelm_tools.bench import frame_scaling
from dancelm_tools.bench.frame_sampler import FLAT_OF, run, worker


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", choices=sorted(FLAT_OF), default="frame-demo")
    p.add_argument("--model", help="a frame model file to time (default: random weights)")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument(
        "--frames", type=int, help="frames generated per frame-model run (240; --scaling 300)"
    )
    p.add_argument("--flat-frames", type=int, default=12, help="frames per flat-model run")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--json", action="store_true")
    p.add_argument("--scaling", action="store_true", help="variations x threads, and the ceiling")
    p.add_argument("--variations", default="1,4,16,64", help="--scaling: batch sizes")
    p.add_argument("--thread-counts", default="1,2", help="--scaling: thread counts")
    p.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--worker-scaling", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--batch", type=int, default=1, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.frames is None:
        args.frames = 300 if args.scaling or args.worker_scaling else 240
    if args.worker_scaling:
        print(json.dumps(frame_scaling.worker(args)))
        return 0
    if args.scaling:
        return frame_scaling.run(args)
    if args.worker:
        print(json.dumps(worker(args)))
        return 0
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
