"""What the sampler benchmarks share: a case measured in a fresh process of its own (so that
its peak memory is its own), that process's memory, and medians of timed runs."""

from __future__ import annotations

import json
import os
import resource
import statistics
import subprocess
import sys
import time

from dancelm_tools import SCRIPTS


def rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def peak_rss_bytes() -> int:
    """VmHWM: the peak of this process image (ru_maxrss would carry the parent's peak
    across fork and exec)."""
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) * 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def timed(fn, repeats: int, *args) -> tuple[float, float]:
    """Median wall and CPU seconds of `repeats` runs of fn(*args)."""
    walls, cpus = [], []
    for _ in range(repeats):
        t, c = time.perf_counter(), time.process_time()
        fn(*args)
        walls.append(time.perf_counter() - t)
        cpus.append(time.process_time() - c)
    return statistics.median(walls), statistics.median(cpus)


def run_worker(command: str, flags: list[str]) -> dict:
    """Runs scripts/COMMAND with FLAGS (its hidden --worker mode) in a fresh process, with
    the dancelm_native that this process loaded; returns the JSON of its last stdout line."""
    import dancelm_native as dn

    env = dict(os.environ, PYTHONPATH=os.pathsep.join([SCRIPTS, os.path.dirname(dn.__file__)]))
    out = subprocess.run(
        [sys.executable, os.path.join(SCRIPTS, command), *flags],
        capture_output=True,
        text=True,
        env=env,
    )
    if out.returncode != 0:
        raise RuntimeError(f"{command} {' '.join(flags)} failed:\n{out.stderr}")
    return json.loads(out.stdout.strip().splitlines()[-1])
