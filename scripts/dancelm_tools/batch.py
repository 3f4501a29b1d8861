"""Runs a shot list: every shot in its own headless Blender process, N at a time.

    python3 scripts/batch.py SHOTS.csv|SHOTS.json [--jobs N] [--output-root DIR] [--model FILE]
        [--blender EXE] [--logs DIR] [--shot NAME_OR_NUMBER ...] [--force] [--check]

The shot list (docs/FORMAT.md, "Shot list") is checked whole before anything runs; bad rows
are reported with their line and field (exit code 2). Each shot runs scripts/generate.py
(shot_run.py has the command). A shot whose outputs are complete and newer than its inputs
is skipped, so a rerun continues after a crash or Ctrl+C. A failing shot does not stop the
others; its log is kept and named in the summary. Prints a line per shot, then a summary
table; the exit code is 0 when every shot is done (ok or skipped), 1 when one failed or
was ended by a signal, 130 when the batch itself was stopped.

Standard library only (a farm worker runs it with its own python3).
"""
from __future__ import annotations

import argparse
import os
import shlex
import shutil
import signal
import sys
import threading
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from shot_list import ShotListError, load_shot_list  # noqa: E402
from shot_run import (LiveProcesses, Outcome, Runner, command, remove_partial, run_shot, skipped,  # noqa: E402
                      up_to_date)

EXIT_FAILED, EXIT_BAD_INPUT, EXIT_STOPPED = 1, 2, 130


class OneLineParser(argparse.ArgumentParser):
    def error(self, message):
        fail(message)


def fail(message: str):
    print(f"batch.py: error: {message}", file=sys.stderr, flush=True)
    sys.exit(EXIT_BAD_INPUT)


def available_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got '{text}'") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a number of at least 1, got {value}")
    return value


def parse_args(argv):
    p = OneLineParser(prog="batch.py", description=__doc__.splitlines()[0])
    p.add_argument("shots", help="the shot list (.json or .csv)")
    p.add_argument("--jobs", type=positive_int, help="shots at a time (default: the cores available)")
    p.add_argument("--threads", type=positive_int,
                   help="exactly this many sampler threads per shot (default: up to the cores shared out "
                        "among the jobs, fewer while other programs keep them busy)")
    p.add_argument("--output-root", help="folder the rows' output paths are relative to "
                                         "(default: the shot list's folder)")
    p.add_argument("--model", default="", help="model of the rows that name none "
                                               "(default: the add-on's preference, else its bundled model)")
    p.add_argument("--blender", default=os.environ.get("DANCELM_BLENDER", "blender"),
                   help="Blender executable, or a Python with the bpy module (a name starting with "
                        "'python'); default $DANCELM_BLENDER, else 'blender'")
    p.add_argument("--logs", help="folder for the shots' logs (default: OUTPUT_ROOT/logs)")
    p.add_argument("--shot", action="append", default=[], metavar="NAME_OR_NUMBER",
                   help="run only this shot: its name, or its number in the list (1 = the first); repeatable")
    p.add_argument("--force", action="store_true", help="run shots even when their outputs are up to date")
    p.add_argument("--check", action="store_true",
                   help="check the shot list, print each shot's command, run nothing")
    return p.parse_args(argv)


def select(shots: list, wanted: list) -> list:
    if not wanted:
        return shots
    by_name = {s.shot: s for s in shots}
    chosen = []
    for w in wanted:
        number = int(w) if w.isdigit() else None
        if w in by_name and number is not None and 1 <= number <= len(shots) and shots[number - 1].shot != w:
            fail(f"--shot {w}: both the name of a shot and the number of shot '{shots[number - 1].shot}'")
        if w in by_name:
            shot = by_name[w]
        elif number is not None and 1 <= number <= len(shots):
            shot = shots[number - 1]
        else:
            fail(f"--shot {w}: no shot of that name, nor a number from 1 to {len(shots)}")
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
        return (f"{name} ok: {o.shot.frames} frames x {o.shot.variations} in {o.seconds:.2f} s "
                f"({rate} frames/s), {o.wall:.1f} s in Blender")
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
        rows.append((o.shot.shot, o.status.upper() if o.status == "failed" else o.status,
                     seconds_text(o.seconds), "-" if o.frames_per_s is None else f"{o.frames_per_s:.1f}",
                     "-" if o.wall is None else f"{o.wall:.1f} s", outputs))
    widths = [max(len(r[k]) for r in rows + [head]) for k in range(len(head) - 1)]
    lines = []
    for r in [head] + rows:
        lines.append("  ".join(c.ljust(w) for c, w in zip(r, widths)) + "  " + r[-1])
    counts = {s: sum(o.status == s for o in outcomes) for s in ("ok", "skipped", "failed", "interrupted", "not run")}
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
                print(f"[start] {shot.shot}: {shot.frames} frames on '{shot.armature}' in {shown(shot.blend)}",
                      flush=True)
        try:
            return run_shot(shot, runner, live)
        except OSError as e:  # e.g. an output folder that cannot be made: this shot fails, not the batch
            return Outcome(shot, "failed", reason=f"{e.strerror}: {e.filename}" if e.filename else str(e))

    def stop(signum, frame):  # Ctrl+C (SIGINT) or SIGTERM: no new shot starts from now on
        live.stopping.set()
        raise KeyboardInterrupt

    stopped = False
    previous = {sig: signal.signal(sig, stop) for sig in (signal.SIGINT, signal.SIGTERM)} \
        if threading.current_thread() is threading.main_thread() else {}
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
        print("batch.py: stopping: ending the running shots (their partial files are removed)",
              file=sys.stderr, flush=True)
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


def main(argv) -> int:
    args = parse_args(argv)
    if args.model and not os.path.isfile(args.model):
        fail(f"--model: no such file '{args.model}'")
    if not os.path.isfile(args.shots):
        fail(f"no such shot list '{args.shots}'")
    try:
        shots = load_shot_list(args.shots, args.output_root, args.model)
    except ShotListError as e:
        for problem in e.problems:
            print(f"batch.py: error: {problem}", file=sys.stderr)
        print(f"batch.py: {len(e.problems)} problem(s) in {args.shots}; nothing was run", file=sys.stderr)
        return EXIT_BAD_INPUT
    shots = select(shots, args.shot)
    if shutil.which(args.blender) is None:
        fail(f"--blender: '{args.blender}' is not an executable (install Blender, or name it with --blender)")
    cores = available_cores()
    jobs = min(args.jobs or cores, len(shots))
    root = os.path.abspath(args.output_root) if args.output_root else os.path.dirname(os.path.abspath(args.shots))
    runner = Runner(blender=args.blender, threads=args.threads or max(1, cores // jobs),
                    fixed_threads=args.threads is not None,
                    logs=os.path.abspath(args.logs) if args.logs else os.path.join(root, "logs"))
    if args.check:
        print(f"batch.py: {args.shots}: {len(shots)} shot(s), all rows valid")
        for s in shots:
            print(f"{s.shot}: {shlex.join(command(s, runner))}")
        return 0
    print(f"batch.py: {len(shots)} shot(s) from {args.shots}, {jobs} at a time, "
          f"{'' if runner.fixed_threads else 'up to '}{runner.threads} sampler thread(s) each; "
          f"logs in {shown(runner.logs)}", flush=True)
    try:
        outcomes, stopped = run_batch(shots, runner, jobs, args.force)
    except KeyboardInterrupt:  # before any shot started: nothing to end or clean
        print("batch.py: stopped", file=sys.stderr)
        return EXIT_STOPPED
    print()
    print(summary_table(outcomes), flush=True)
    if stopped:
        return EXIT_STOPPED
    return 0 if all(o.status in ("ok", "skipped") for o in outcomes) else EXIT_FAILED


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
