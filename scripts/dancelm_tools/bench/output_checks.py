"""How long a writer takes to refuse an output it cannot write (the logic behind
scripts/bench_output_checks.py): each writer is run on a request that would take minutes to
hours (64 variations x 100,000 frames, a corpus, a training run) with an output that cannot
be written, and the wall time to its error is measured (the median of --repeats runs, the
process start included), beside the check itself in Python for 64 variations' files."""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

from dancelm_tools import REPO, SCRIPTS, build_dir
from dancelm_tools.output_paths import check_output_files

TARGET_S = 1.0


def timed_run(cmd: list, env: dict) -> tuple[float, int, str]:
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    return time.perf_counter() - t0, p.returncode, p.stderr.strip().splitlines()[-1:]


def run(repeats: int = 5) -> dict:
    model = os.path.join(REPO, "addon", "dancelm", "models", "demo.safetensors")
    cli = os.path.join(build_dir(), "dancelm")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([build_dir(), SCRIPTS]))
    py = sys.executable
    out = {"load_average_1min": round(os.getloadavg()[0], 2)}
    with tempfile.TemporaryDirectory() as tmp:
        blocked = os.path.join(tmp, "a_file")
        open(blocked, "w").close()
        missing = os.path.join(tmp, "missing", "out.bvh")
        cases = {
            "cli_generate_64x100000": [cli, "generate", model, "--frames", "100000",
                                       "--variations", "64", "--out", missing],
            "cli_convert": [cli, "convert", os.path.join(REPO, "tests", "fixtures", "x.bvh"),
                            os.path.join(blocked, "out.bvh")],
            "train_py_run_folder": [py, os.path.join(SCRIPTS, "train.py"), "--corpus", tmp,
                                    "--out", os.path.join(blocked, "run")],
            "prepare_data_py_out": [py, os.path.join(SCRIPTS, "prepare_data.py"), "--out",
                                    os.path.join(blocked, "corpus"), "--bvh-dir", tmp],
        }  # fmt: skip
        for name, cmd in cases.items():
            if not os.path.exists(cmd[0]):
                out[name] = {"skipped": f"{cmd[0]} is not built"}
                continue
            runs = [timed_run(cmd, env) for _ in range(repeats)]
            out[name] = {
                "seconds_to_refusal": round(statistics.median(r[0] for r in runs), 3),
                "exit_code": runs[0][1],
                "error": runs[0][2][0] if runs[0][2] else "",
            }
        files = [os.path.join(tmp, f"out.v{v}.bvh") for v in range(1, 65)]
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            check_output_files(files)
            times.append(time.perf_counter() - t0)
        out["python_check_64_files_ms"] = round(1e3 * statistics.median(times), 3)
    slowest = max(v["seconds_to_refusal"] for v in out.values() if isinstance(v, dict) and
                  "seconds_to_refusal" in v)  # fmt: skip
    out["slowest_refusal_s"] = slowest
    out["target_s"] = TARGET_S
    out["target_met"] = slowest <= TARGET_S
    return out


def main(repeats: int) -> int:
    print(json.dumps(run(repeats)))
    return 0
