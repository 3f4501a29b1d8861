"""Runs a shot list: every shot in its own headless Blender process, N at a time.

    python3 scripts/batch.py SHOTS.csv|SHOTS.json [--jobs N] [--output-root DIR] [--model FILE]
        [--blender EXE] [--logs DIR] [--shot NAME_OR_NUMBER ...] [--force] [--check]

The shot list (docs/FORMAT.md, "Shot list") is checked whole before anything runs; bad rows
are reported with their line and field (exit code 2). Each shot runs
scripts/blender/generate.py (dancelm_tools/farm/shot_run.py has the command). A shot whose
outputs are complete and newer than its inputs
is skipped, so a rerun continues after a crash or Ctrl+C. A failing shot does not stop the
others; its log is kept and named in the summary. Prints a line per shot, then a summary
table; the exit code is 0 when every shot is done (ok or skipped), 1 when one failed or
was ended by a signal, 130 when the batch itself was stopped.

Standard library only (a farm worker runs it with its own python3).
"""

from __future__ import annotations

import os
import shlex
import shutil
import sys

from dancelm_tools.cli import EXIT_BAD_INPUT, OneLineParser, fail, positive_int
from dancelm_tools.farm.batch import (
    EXIT_FAILED,
    EXIT_STOPPED,
    PROG,
    available_cores,
    run_batch,
    select,
    shown,
    summary_table,
)
from dancelm_tools.farm.shot_list import ShotListError, load_shot_list
from dancelm_tools.farm.shot_run import Runner, command


def parse_args(argv):
    p = OneLineParser(prog=PROG, description=__doc__.splitlines()[0])
    p.add_argument("shots", help="the shot list (.json or .csv)")
    p.add_argument(
        "--jobs", type=positive_int, help="shots at a time (default: the cores available)"
    )
    p.add_argument(
        "--threads",
        type=positive_int,
        help="exactly this many sampler threads per shot (default: up to the cores shared out "
        "among the jobs, fewer while other programs keep them busy)",
    )
    p.add_argument(
        "--output-root",
        help="folder the rows' output paths are relative to (default: the shot list's folder)",
    )
    p.add_argument(
        "--model",
        default="",
        help="model of the rows that name none "
        "(default: the add-on's preference, else its bundled model)",
    )
    p.add_argument(
        "--blender",
        default=os.environ.get("DANCELM_BLENDER", "blender"),
        help="Blender executable, or a Python with the bpy module (a name starting with "
        "'python'); default $DANCELM_BLENDER, else 'blender'",
    )
    p.add_argument("--logs", help="folder for the shots' logs (default: OUTPUT_ROOT/logs)")
    p.add_argument(
        "--shot",
        action="append",
        default=[],
        metavar="NAME_OR_NUMBER",
        help="run only this shot: its name, or its number in the list (1 = the first); repeatable",
    )
    p.add_argument(
        "--force", action="store_true", help="run shots even when their outputs are up to date"
    )
    p.add_argument(
        "--check",
        action="store_true",
        help="check the shot list, print each shot's command, run nothing",
    )
    return p.parse_args(argv)


def main(argv) -> int:
    args = parse_args(argv)
    if args.model and not os.path.isfile(args.model):
        fail(PROG, f"--model: no such file '{args.model}'")
    if not os.path.isfile(args.shots):
        fail(PROG, f"no such shot list '{args.shots}'")
    try:
        shots = load_shot_list(args.shots, args.output_root, args.model)
    except ShotListError as e:
        for problem in e.problems:
            print(f"batch.py: error: {problem}", file=sys.stderr)
        print(
            f"batch.py: {len(e.problems)} problem(s) in {args.shots}; nothing was run",
            file=sys.stderr,
        )
        return EXIT_BAD_INPUT
    shots = select(shots, args.shot)
    if shutil.which(args.blender) is None:
        fail(
            PROG,
            f"--blender: '{args.blender}' is not an executable (install Blender, or name "
            "it with --blender)",
        )
    cores = available_cores()
    jobs = min(args.jobs or cores, len(shots))
    root = (
        os.path.abspath(args.output_root)
        if args.output_root
        else os.path.dirname(os.path.abspath(args.shots))
    )
    runner = Runner(
        blender=args.blender,
        threads=args.threads or max(1, cores // jobs),
        fixed_threads=args.threads is not None,
        logs=os.path.abspath(args.logs) if args.logs else os.path.join(root, "logs"),
    )
    if args.check:
        print(f"batch.py: {args.shots}: {len(shots)} shot(s), all rows valid")
        for s in shots:
            print(f"{s.shot}: {shlex.join(command(s, runner))}")
        return 0
    print(
        f"batch.py: {len(shots)} shot(s) from {args.shots}, {jobs} at a time, "
        f"{'' if runner.fixed_threads else 'up to '}{runner.threads} sampler thread(s) each; "
        f"logs in {shown(runner.logs)}",
        flush=True,
    )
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
