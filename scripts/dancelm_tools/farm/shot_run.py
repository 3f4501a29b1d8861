"""One shot of a batch: its per-shot command (scripts/blender/generate.py in its own Blender
process), whether its outputs are already up to date, its log, and its done record.

The per-shot command is the documented headless path:
    blender --background SCENE.blend --python-exit-code 1 --python scripts/blender/generate.py \
        -- FLAGS
or, with a Python that has the bpy module (its name starts with "python"):
    PYTHON scripts/blender/generate.py --scene SCENE.blend FLAGS

generate.py writes every output under a temporary name and renames them all at the end;
after it succeeds, the shot's done record (<out>.done.json, written last, also under a
temporary name first) states what produced the outputs. A shot is up to date when its
record matches its settings, every output exists, and none of them is older than the
shot's inputs (the scene and the model).
"""

from __future__ import annotations

import datetime
import glob
import json
import os
import shlex
import signal
import subprocess
import threading
import time
from dataclasses import dataclass, field

from dancelm_tools import REPO
from dancelm_tools.farm.shot_list import Shot
from dancelm_tools.output_paths import check_output_files, write_via_temporary

GENERATE = os.path.join(REPO, "scripts", "blender", "generate.py")
RECORD_FORMAT = "dancelm-shot-record"


@dataclass
class Runner:
    blender: str = "blender"  # a Blender executable, or a Python with the bpy module
    threads: int = 1  # each shot's share of the cores: its OMP_NUM_THREADS
    fixed_threads: bool = False  # exactly `threads` sampler threads; else at most (fewer when
    #                              the cores are busy: OpenMP's dynamic adjustment,
    #                              generate.py --threads 0)
    logs: str = ""  # folder of the shots' logs


@dataclass
class Outcome:
    shot: Shot
    status: str  # ok, skipped, failed, interrupted, not run
    reason: str = ""
    seconds: float | None = None  # the sampler's generation time
    frames_per_s: float | None = None  # frames generated (all variations) per second of it
    wall: float | None = None  # the whole Blender process, start-up and preview included
    outputs: list = field(default_factory=list)
    log: str = ""


def music_flags(beats: str) -> list:
    """generate.py's --music-* flags of a shot's normalised `beats` (shot_list._beats)."""
    if not beats:
        return []
    kind, _, rest = beats.partition(" ")
    if kind == "tempo":
        bpm, frame = rest.split()
        return [("--music-source", "TEMPO"), ("--music-bpm", bpm), ("--music-first-beat", frame)]
    if kind == "file":
        return [("--music-source", "FILE"), ("--music-beats-file", rest)]
    return [("--music-source", kind.upper())]  # scene, markers


def uses_bpy_module(executable: str) -> bool:
    return os.path.basename(executable).lower().startswith("python")


def generate_flags(shot: Shot, threads: int, report: str) -> list:
    """generate.py's flags for a shot (everything but the scene); threads 0: the sampler's
    own choice, up to OMP_NUM_THREADS."""
    flags = [
        "--armature",
        shot.armature,
        "--frames",
        str(shot.frames),
        "--seed",
        str(shot.seed),
        "--variations",
        str(shot.variations),
        "--threads",
        str(threads),
        "--out",
        shot.out,
        "--report",
        report,
    ]
    optional = [
        ("--prompt-start", shot.prompt_start),
        ("--prompt-end", shot.prompt_end),
        ("--controlled", ",".join(shot.controlled)),
        ("--dancer", shot.dancer),
        ("--genre", shot.genre),
        ("--music", shot.music),
        ("--temperature", shot.temperature),
        ("--top-p", shot.top_p),
        ("--top-k", shot.top_k),
        ("--guidance", shot.guidance),
        *music_flags(shot.beats),
        ("--rig-preset", shot.rig_preset),
        ("--model", shot.model),
        ("--bvh", shot.bvh),
        ("--render", shot.preview),
        ("--render-size", shot.preview_size),
    ]
    for flag, value in optional:
        if value not in (None, ""):
            flags += [flag, f"{value:g}" if isinstance(value, float) else str(value)]
    if shot.feet_on_floor is not None:
        flags.append("--feet-on-floor" if shot.feet_on_floor else "--no-feet-on-floor")
    return flags


def command(shot: Shot, runner: Runner, report: str = "") -> list:
    """The per-shot command line."""
    flags = generate_flags(
        shot,
        runner.threads if runner.fixed_threads else 0,
        report or report_path(shot, runner.logs),
    )
    if uses_bpy_module(runner.blender):
        return [runner.blender, GENERATE, "--scene", shot.blend, *flags]
    return [
        runner.blender,
        "--background",
        shot.blend,
        "--python-exit-code",
        "1",
        "--python",
        GENERATE,
        "--",
        *flags,
    ]


def child_environment(runner: Runner, environ) -> dict:
    """The environment of a shot's process: ours, with the sampler's thread count. Debian's
    Blender takes its Python (standard library, numpy) from the first python3 on PATH;
    started through pyenv's shim, this script has pyenv's interpreter folder first on PATH,
    whose Python lacks the numpy Blender needs, so such folders are left out for Blender."""
    env = dict(environ, OMP_NUM_THREADS=str(runner.threads))
    pyenv = env.get("PYENV_ROOT")
    if pyenv and not uses_bpy_module(runner.blender):
        versions = os.path.join(os.path.realpath(pyenv), "versions") + os.sep
        env["PATH"] = os.pathsep.join(
            p
            for p in env.get("PATH", "").split(os.pathsep)
            if not os.path.realpath(p).startswith(versions)
        )
    return env


def log_path(shot: Shot, logs: str) -> str:
    return os.path.join(logs, f"{shot.shot}.log")


def report_path(shot: Shot, logs: str) -> str:
    return os.path.join(logs, f"{shot.shot}.report.json")


def record_path(shot: Shot) -> str:
    return shot.out + ".done.json"


# --- resume ------------------------------------------------------------------------------
def read_record(shot: Shot) -> dict | None:
    try:
        with open(record_path(shot), encoding="utf-8") as f:
            record = json.load(f)
    except (OSError, ValueError):
        return None
    return record if isinstance(record, dict) and record.get("format") == RECORD_FORMAT else None


def up_to_date(shot: Shot) -> dict | None:
    """The shot's done record when its outputs are complete and newer than its inputs."""
    record = read_record(shot)
    if record is None or record.get("settings") != shot.settings():
        return None
    try:
        newest_input = max(os.stat(p).st_mtime for p in shot.inputs())
        oldest_output = min(os.stat(p).st_mtime for p in shot.outputs() + [record_path(shot)])
    except OSError:  # an input or an output is missing
        return None
    return record if oldest_output >= newest_input else None


def partial_files(shot: Shot) -> list:
    """Files a killed run of this shot may have left under temporary names."""
    found = []
    for final in shot.outputs() + [record_path(shot)]:
        found += glob.glob(glob.escape(final) + ".part*")
    return sorted(set(found))


def remove_partial(shot: Shot) -> None:
    for path in partial_files(shot):
        try:
            os.remove(path)
        except FileNotFoundError:
            pass


# --- running ---------------------------------------------------------------------------------
def failure_reason(log: str, returncode: int) -> str:
    """The line that says why a shot failed: generate.py's error line, else Blender's last
    Python error, else how the process ended."""
    try:
        with open(log, encoding="utf-8", errors="replace") as f:
            lines = [line.rstrip() for line in f]
    except OSError:
        lines = []
    for line in reversed(lines):
        if line.startswith("generate.py: error: "):
            return line[len("generate.py: error: ") :]
    for line in reversed(lines):
        if (
            line.startswith(("Error:", "RuntimeError:", "ValueError:", "Exception:", "OSError:"))
            or "Error: " in line[:40]
        ):
            return line.strip()
    if returncode < 0:
        return f"Blender was killed by signal {-returncode}"
    if returncode != 0:
        return f"Blender exited with code {returncode}"
    return "Blender exited without writing generate.py's report"


class LiveProcesses:
    """The shot processes running now, so that a stopped batch can end them."""

    def __init__(self):
        self._lock = threading.Lock()
        self._running = set()
        self.stopping = threading.Event()

    def start(self, cmd: list, **popen_args):
        """A started process, or None once the batch is stopping."""
        with self._lock:
            if self.stopping.is_set():
                return None
            process = subprocess.Popen(cmd, **popen_args)
            self._running.add(process)
            return process

    def finished(self, process) -> None:
        with self._lock:
            self._running.discard(process)

    def stop_all(self, grace_s: float = 5.0) -> None:
        """Ends every running shot: SIGTERM, then SIGKILL for any still alive after grace_s."""
        with self._lock:
            self.stopping.set()
            running = list(self._running)
        for p in running:
            p.terminate()
        deadline = time.monotonic() + grace_s
        for p in running:
            try:
                p.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                p.kill()


def run_shot(shot: Shot, runner: Runner, live: LiveProcesses) -> Outcome:
    """Runs one shot to the end (the caller skips shots that are up to date)."""
    log, report, record = (
        log_path(shot, runner.logs),
        report_path(shot, runner.logs),
        record_path(shot),
    )
    for stale in (record, report):
        if os.path.exists(stale):
            os.remove(stale)
    remove_partial(shot)
    for folder in [runner.logs] + [os.path.dirname(p) for p in shot.outputs()]:
        try:
            os.makedirs(folder, exist_ok=True)
        except OSError as e:
            return Outcome(
                shot, "failed", reason=f"the folder '{folder}' cannot be made ({e.strerror})"
            )
    try:  # on the worker that runs the shot, before Blender starts
        check_output_files(shot.outputs() + [log, report], f"shot {shot.shot} output")
    except ValueError as e:
        return Outcome(shot, "failed", reason=str(e))
    cmd = command(shot, runner, report)
    env = child_environment(runner, os.environ)
    t0 = time.perf_counter()
    with open(log, "w", encoding="utf-8") as f:
        f.write(f"# shot {shot.shot}: {shlex.join(cmd)}\n")
        f.flush()
        process = live.start(
            cmd, stdout=f, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env
        )
        if process is None:
            return Outcome(shot, "not run", reason="the batch was stopped first", log=log)
        try:
            returncode = process.wait()
        finally:
            live.finished(process)
    wall = time.perf_counter() - t0
    outcome = Outcome(shot, "failed", wall=wall, log=log)
    if returncode != 0 or not os.path.isfile(report):
        remove_partial(shot)
        if live.stopping.is_set():
            outcome.status, outcome.reason = "interrupted", "stopped with the batch"
        elif returncode in (-signal.SIGINT, -signal.SIGTERM):
            # Ctrl+C reaches the shot's process too, which may end before the batch notices.
            outcome.status, outcome.reason = "interrupted", f"ended by signal {-returncode}"
        else:
            outcome.reason = failure_reason(log, returncode)
        return outcome
    try:
        with open(report, encoding="utf-8") as f:
            done = json.load(f)
        seconds = float(done["seconds"])
    except (OSError, ValueError, KeyError, TypeError) as e:
        outcome.reason = f"generate.py's report {report} cannot be read ({e})"
        return outcome
    missing = [p for p in shot.outputs() if not os.path.isfile(p)]
    if missing:
        outcome.reason = f"generate.py did not write {', '.join(missing)}"
        return outcome
    frames_per_s = shot.frames * shot.variations / seconds if seconds > 0 else None
    write_record(
        shot,
        {
            "format": RECORD_FORMAT,
            "version": 1,
            "shot": shot.shot,
            "settings": shot.settings(),
            "command": cmd,
            "outputs": shot.outputs(),
            "seconds": seconds,
            "frames_per_s": frames_per_s,
            "wall_seconds": round(wall, 3),
            "action": done.get("action"),
            "generated": done.get("generated"),
            "blender": done.get("blender"),
            "finished": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        },
    )
    os.remove(report)
    return Outcome(
        shot,
        "ok",
        seconds=seconds,
        frames_per_s=frames_per_s,
        wall=wall,
        outputs=shot.outputs(),
        log=log,
    )


def write_record(shot: Shot, record: dict) -> None:
    with write_via_temporary(record_path(shot)) as partial, open(partial, "w") as f:
        json.dump(record, f, indent=1)


def skipped(shot: Shot, record: dict) -> Outcome:
    return Outcome(
        shot,
        "skipped",
        reason="outputs up to date",
        seconds=record.get("seconds"),
        frames_per_s=record.get("frames_per_s"),
        outputs=shot.outputs(),
    )
