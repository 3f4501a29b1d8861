"""Speed of the mapping engine's detection of a 200-bone rig (target: at most 50 ms): the
median of R runs of dancelm_native.map_rig on a humanoid with fingers, twist, face, IK and
helper bones that no preset names. Prints one JSON line. A figure-printing script, not a
timed test.

    bench_mapping.py [--bones N] [--repeats R]
"""

from __future__ import annotations

import argparse
import json
import sys

from dancelm_tools.bench.mapping import run


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--bones", type=int, default=200)
    p.add_argument("--repeats", type=int, default=21)
    args = p.parse_args(argv)
    print(json.dumps(run(args.bones, args.repeats)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
