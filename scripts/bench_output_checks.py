"""How long each writer takes to refuse an output it cannot write, before any work (target:
at most 1 s, process start included): dancelm generate (64 variations x 100,000 frames),
dancelm convert, train.py's run folder, prepare_data.py's corpus folder, and the check of
64 variations' files in Python. Prints one JSON line.

    bench_output_checks.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import sys

from dancelm_tools.bench import output_checks


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=5)
    args = p.parse_args(argv)
    return output_checks.main(args.repeats)


if __name__ == "__main__":
    sys.exit(main())
