"""Running a checked shot list (dancelm_tools.farm.shot_list), N shots at a time, each in its own
headless Blender process (dancelm_tools.farm.shot_run): the logic behind scripts/batch.py, whose
help says what a run does and its exit codes. Standard library only.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait

from dancelm_tools.cli import fail
from dancelm_tools.farm.shot_run import (
    LiveProcesses,
    Outcome,
    Runner,
    remove_partial,
    run_shot,
    skipped,
    up_to_date,
)

EXIT_FAILED, EXIT_STOPPED = 1, 130
PROG = "batch.py"


def available_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def select(shots: list, wanted: list) -> list:
    if not wanted:
        return shots
    by_name = {s.shot: s for s in shots}
    chosen = []
    for w in wanted:
        number = int(w) if w.isdigit() else None
        if (
            w in by_name
            and number is not None
            and 1 <= number <= len(shots)
            and shots[number - 1].shot != w
        ):
            fail(
                PROG,
                f"--shot {w}: both the name of a shot and the number of shot "
                f"'{shots[number - 1].shot}'",
            )
        if w in by_name:
            shot = by_name[w]
        elif number is not None and 1 <= number <= len(shots):
            shot = shots[number - 1]
        else:
            fail(PROG, f"--shot {w}: no shot of that name, nor a number from 1 to {len(shots)}")
        if shot not in chosen:
            chosen.append(shot)
    return chosen


def shown(path: str) -> str:
    """A path as short as it is unambiguous: relative to the working folder when inside it."""
    rel = os.path.relpath(path)
    return path if rel.startswith("..") else rel


def seconds_text(x) -> str:
    return "-" if x is None else f"{x:.2f} s"


def progress_line(done: int, total: int, o) -> str:
    name = f"[{done}/{total}] {o.shot.shot}"
    if o.status == "ok":
        rate = "-" if o.frames_per_s is None else f"{o.frames_per_s:.1f}"
        return (
            f"{name} ok: {o.shot.frames} frames x {o.shot.variations} in {o.seconds:.2f} s "
            f"({rate} frames/s), {o.wall:.1f} s in Blender"
        )
    if o.status == "skipped":
        return f"{name} skipped: {o.reason}"
    if o.status == "failed":
        return f"{name} FAILED: {o.reason}" + (f" (log: {shown(o.log)})" if o.log else "")
    return f"{name} {o.status}: {o.reason}"


def summary_table(outcomes: list) -> str:
    head = ("shot", "status", "generation", "frames/s", "wall", "outputs")
    rows = []
    for o in outcomes:
        log = f"log: {shown(o.log)}" if o.log else ""
        if o.status == "failed":
            outputs = f"{o.reason} ({log})" if log else o.reason
        elif o.status in ("interrupted", "not run"):
            outputs = log or "-"
        else:
            outputs = ", ".join(shown(p) for p in o.outputs) or "-"
        rows.append(
            (
                o.shot.shot,
                o.status.upper() if o.status == "failed" else o.status,
                seconds_text(o.seconds),
                "-" if o.frames_per_s is None else f"{o.frames_per_s:.1f}",
                "-" if o.wall is None else f"{o.wall:.1f} s",
                outputs,
            )
        )
    widths = [max(len(r[k]) for r in rows + [head]) for k in range(len(head) - 1)]
    lines = []
    for r in [head] + rows:
        lines.append("  ".join(c.ljust(w) for c, w in zip(r, widths)) + "  " + r[-1])
    counts = {
        s: sum(o.status == s for o in outcomes)
        for s in ("ok", "skipped", "failed", "interrupted", "not run")
    }
    told = [f"{n} {s}" for s, n in counts.items() if n or s in ("ok", "failed")]
    lines.append(f"{len(outcomes)} shot{'s' * (len(outcomes) != 1)}: {', '.join(told)}")
    return "\n".join(lines)


def run_batch(shots: list, runner: Runner, jobs: int, force: bool) -> tuple:
    """(outcomes in list order, whether the batch was stopped)."""
    outcomes = {}
    todo = []
    done = 0
    for shot in shots:
        record = None if force else up_to_date(shot)
        if record is not None:
            done += 1
            outcomes[shot.shot] = skipped(shot, record)
            print(progress_line(done, len(shots), outcomes[shot.shot]), flush=True)
        else:
            todo.append(shot)
    live = LiveProcesses()
    print_lock = threading.Lock()

    def one(shot):
        with print_lock:
            if not live.stopping.is_set():
                print(
                    f"[start] {shot.shot}: {shot.frames} frames on '{shot.armature}' "
                    f"in {shown(shot.blend)}",
                    flush=True,
                )
        try:
            return run_shot(shot, runner, live)
        except (
            OSError
        ) as e:  # e.g. an output folder that cannot be made: this shot fails, not the batch
            return Outcome(
                shot, "failed", reason=f"{e.strerror}: {e.filename}" if e.filename else str(e)
            )

    def stop(signum, frame):  # Ctrl+C (SIGINT) or SIGTERM: no new shot starts from now on
        live.stopping.set()
        raise KeyboardInterrupt

    stopped = False
    previous = (
        {sig: signal.signal(sig, stop) for sig in (signal.SIGINT, signal.SIGTERM)}
        if threading.current_thread() is threading.main_thread()
        else {}
    )
    pool = ThreadPoolExecutor(max_workers=max(1, jobs))
    futures = {pool.submit(one, s): s for s in todo}
    pending = set(futures)
    try:
        while pending:
            finished, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
            for f in finished:
                o = f.result()
                done += 1
                outcomes[o.shot.shot] = o
                with print_lock:
                    print(progress_line(done, len(shots), o), flush=True)
    except KeyboardInterrupt:
        stopped = True
        print(
            "batch.py: stopping: ending the running shots (their partial files are removed)",
            file=sys.stderr,
            flush=True,
        )
        live.stop_all()
        for f in pending:
            f.cancel()
        for f, shot in futures.items():
            if f.cancelled():
                outcomes[shot.shot] = Outcome(shot, "not run", reason="the batch was stopped first")
            else:
                outcomes[shot.shot] = f.result()
        for shot in todo:
            remove_partial(shot)
    finally:
        pool.shutdown(wait=True)
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return [outcomes[s.shot] for s in shots], stopped
