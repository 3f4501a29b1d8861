"""scripts/batch.py without Blender: bad shot lists stop it before any process starts, --check
prints the per-shot commands, --shot picks rows, the resume rule (done record, outputs,
modification times), the cleaning of temporary files, and the farm files: the OpenJD
template passes `openjd check` and has a task per row; the Flamenco job type compiles
(node, against a stand-in for Flamenco's author API). Running shots in Blender:
tests/blender/test_batch_shots.py."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from dancelm_tools.farm import shot_run
from dancelm_tools.farm.shot_list import load_shot_list

REPO = Path(__file__).resolve().parents[3]
BATCH = REPO / "scripts" / "batch.py"
TEMPLATE = REPO / "farm" / "openjd" / "dancelm_shots.yaml"
FLAMENCO = REPO / "farm" / "flamenco" / "dancelm_shots.js"


@pytest.fixture
def shots_csv(tmp_path):
    (tmp_path / "a.blend").write_bytes(b"BLENDER-v304")
    path = tmp_path / "shots.csv"
    path.write_text(
        "shot,blend,armature,frames,controlled,seed,variations,bvh,preview\n"
        'one,a.blend,Armature,12,"left_shoulder,left_elbow",3,2,one.bvh,one.mp4\n'
        "two,a.blend,Mixamo,6,,,,,\n"
    )
    return path


def fake_blender(tmp_path) -> Path:
    """An executable that only records that it was started."""
    exe = tmp_path / "fake-blender"
    exe.write_text(f'#!/bin/sh\necho "$@" >> {tmp_path / "started.txt"}\nexit 3\n')
    exe.chmod(0o755)
    return exe


def run_batch(*args, cwd=None):
    return subprocess.run(
        [sys.executable, str(BATCH), *map(str, args)],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=cwd,
    )


def test_bad_rows_stop_the_batch_before_anything_runs(tmp_path, shots_csv):
    shots_csv.write_text(
        shots_csv.read_text() + "three,a.blend,Armature,many,,,,,\nfour,b.blend,A,3,,,,,\n"
    )
    exe = fake_blender(tmp_path)
    done = run_batch(shots_csv, "--blender", exe, "--output-root", tmp_path / "out")
    assert done.returncode == 2, done.stderr
    assert done.stderr.splitlines() == [
        "batch.py: error: shots.csv, line 4, field 'frames': expected a whole number, got 'many'",
        f"batch.py: error: shots.csv, line 5, field 'blend': no such file '{tmp_path / 'b.blend'}'",
        "batch.py: 2 problem(s) in " + str(shots_csv) + "; nothing was run",
    ]
    assert not (tmp_path / "started.txt").exists() and not (tmp_path / "out").exists()


def test_a_failing_shot_is_reported_with_its_log(tmp_path, shots_csv):
    exe = fake_blender(tmp_path)
    done = run_batch(shots_csv, "--blender", exe, "--jobs", "2", "--shot", "two", cwd=tmp_path)
    assert done.returncode == 1
    assert "[1/1] two FAILED: Blender exited with code 3 (log: logs/two.log)" in done.stdout
    assert (tmp_path / "started.txt").read_text().count("--armature Mixamo") == 1
    assert (tmp_path / "logs" / "two.log").read_text().startswith("# shot two: ")
    assert done.stdout.rstrip().endswith("1 shot: 0 ok, 1 failed")


def test_a_shot_whose_output_folder_cannot_be_made_fails_alone(tmp_path, shots_csv):
    (tmp_path / "blocker").write_text("a file where a folder should be")
    shots_csv.write_text(
        shots_csv.read_text().replace(
            "two,a.blend,Mixamo,6,,,,,", "two,a.blend,Mixamo,6,,,,blocker/two.bvh,"
        )
    )
    done = run_batch(shots_csv, "--blender", fake_blender(tmp_path), "--jobs", "1", cwd=tmp_path)
    assert done.returncode == 1
    assert (
        f"two FAILED: the folder '{tmp_path / 'blocker'}' cannot be made (File exists)"
        in done.stdout
    )
    # ... and the other shot still ran:
    assert "one FAILED: Blender exited with code 3" in done.stdout
    assert done.stdout.rstrip().endswith("2 shots: 0 ok, 2 failed")


def test_check_prints_each_shots_command_for_either_blender(tmp_path, shots_csv):
    exe = fake_blender(tmp_path)
    done = run_batch(
        shots_csv,
        "--blender",
        exe,
        "--check",
        "--jobs",
        "1",
        "--threads",
        "2",
        "--output-root",
        tmp_path / "o",
    )
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[0] == f"batch.py: {shots_csv}: 2 shot(s), all rows valid"
    one = lines[1].split()
    assert one[:7] == [
        "one:",
        str(exe),
        "--background",
        str(tmp_path / "a.blend"),
        "--python-exit-code",
        "1",
        "--python",
    ]
    flags = one[one.index("--") + 1 :]
    assert flags[flags.index("--controlled") + 1] == "left_shoulder,left_elbow"
    assert (
        flags[flags.index("--threads") + 1] == "2" and flags[flags.index("--variations") + 1] == "2"
    )
    assert flags[flags.index("--bvh") + 1] == str(tmp_path / "o" / "one.bvh")
    assert flags[flags.index("--render") + 1] == str(tmp_path / "o" / "one.mp4")
    assert flags[flags.index("--report") + 1] == str(tmp_path / "o" / "logs" / "one.report.json")
    assert not (tmp_path / "started.txt").exists()
    # A Python with the bpy module runs generate.py itself, the scene passed with --scene.
    python = tmp_path / "python3.11"
    python.symlink_to(sys.executable)
    done = run_batch(shots_csv, "--blender", python, "--check")
    two = done.stdout.splitlines()[2].split()
    assert two[:5] == [
        "two:",
        str(python),
        str(REPO / "scripts" / "blender" / "generate.py"),
        "--scene",
        str(tmp_path / "a.blend"),
    ]
    assert "--controlled" not in two and "--bvh" not in two


def test_shot_picked_by_name_or_number(tmp_path, shots_csv):
    exe = fake_blender(tmp_path)
    done = run_batch(shots_csv, "--blender", exe, "--check", "--shot", "2", "--shot", "one")
    assert [line.split(":")[0] for line in done.stdout.splitlines()[1:]] == ["two", "one"]
    done = run_batch(shots_csv, "--blender", exe, "--check", "--shot", "3")
    assert done.returncode == 2
    assert (
        done.stderr.strip()
        == "batch.py: error: --shot 3: no shot of that name, nor a number from 1 to 2"
    )
    done = run_batch(shots_csv, "--blender", tmp_path / "no-blender-here", "--check")
    assert done.returncode == 2 and "is not an executable" in done.stderr


def test_up_to_date_needs_a_matching_record_every_output_and_newer_files(tmp_path, shots_csv):
    one = load_shot_list(str(shots_csv))[0]
    assert shot_run.up_to_date(one) is None  # nothing written yet
    for path in one.outputs():
        Path(path).write_text("x")
    shot_run.write_record(
        one, {"format": shot_run.RECORD_FORMAT, "settings": one.settings(), "seconds": 1.5}
    )
    assert shot_run.up_to_date(one)["seconds"] == 1.5
    assert shot_run.skipped(one, shot_run.up_to_date(one)).status == "skipped"

    # The scene changed after the outputs were written.
    later = time.time() + 10
    os.utime(one.blend, (later, later))
    assert shot_run.up_to_date(one) is None
    os.utime(one.blend, (later - 3600, later - 3600))
    assert shot_run.up_to_date(one) is not None
    # The row changed (another seed).
    shots_csv.write_text(shots_csv.read_text().replace(",3,2,", ",4,2,"))
    assert shot_run.up_to_date(load_shot_list(str(shots_csv))[0]) is None
    # An output is missing (the second variation's BVH).
    os.remove(one.bvh_files()[1])
    assert shot_run.up_to_date(one) is None


def test_partial_files_of_a_shot_are_found_and_removed(tmp_path, shots_csv):
    one = load_shot_list(str(shots_csv))[0]
    leftovers = [
        "one.blend.part.blend",
        "one.blend.part.blend@",
        "one.bvh.part.bvh",
        "one.bvh.part.v2.bvh",
        "one.mp4.part.mp4.part.mp4",
        "one.blend.done.json.part.json",
    ]
    keep = ["one.blend", "one.bvh", "other.blend.part.blend"]
    for name in leftovers + keep:
        (tmp_path / name).write_text("x")
    assert shot_run.partial_files(one) == sorted(str(tmp_path / n) for n in leftovers)
    shot_run.remove_partial(one)
    assert sorted(
        p.name for p in tmp_path.iterdir() if p.suffix != ".csv" and p.name != "a.blend"
    ) == sorted(keep)


def test_blender_is_not_handed_pyenvs_interpreter_first_on_path():
    environ = {
        "PYENV_ROOT": "/home/a/.pyenv",
        "PATH": "/home/a/.pyenv/versions/3.11.7/bin:/home/a/.pyenv/shims:/usr/bin",
    }
    env = shot_run.child_environment(shot_run.Runner(blender="blender", threads=3), environ)
    assert env["PATH"] == "/home/a/.pyenv/shims:/usr/bin" and env["OMP_NUM_THREADS"] == "3"
    env = shot_run.child_environment(
        shot_run.Runner(blender="/opt/py/bin/python3", threads=1), environ
    )
    assert (
        env["PATH"] == environ["PATH"]
    )  # a Python with bpy is named explicitly: PATH is left alone
    assert (
        shot_run.child_environment(shot_run.Runner(), {"PATH": "/x/bin:/usr/bin"})["PATH"]
        == "/x/bin:/usr/bin"
    )


def test_failure_reason_prefers_generate_error_line(tmp_path):
    log = tmp_path / "x.log"
    log.write_text(
        "Read blend: x\nError: Python: Traceback\n"
        "generate.py: error: --armature: no armature named 'B'\n"
        "Blender quit\n"
    )
    assert shot_run.failure_reason(str(log), 2) == "--armature: no armature named 'B'"
    log.write_text("Read blend\nRuntimeError: something broke\n")
    assert shot_run.failure_reason(str(log), 1) == "RuntimeError: something broke"
    log.write_text("")
    assert shot_run.failure_reason(str(log), -9) == "Blender was killed by signal 9"


def openjd() -> str:
    exe = Path(sys.executable).parent / "openjd"
    found = str(exe) if exe.exists() else shutil.which("openjd")
    if not found:
        pytest.skip("openjd is not installed (pip install -r requirements.txt)")
    return found


def test_openjd_template_passes_check_and_has_a_task_per_row():
    done = subprocess.run([openjd(), "check", str(TEMPLATE)], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "passes validation checks" in done.stdout
    done = subprocess.run(
        [
            openjd(),
            "summary",
            str(TEMPLATE),
            "-p",
            "ShotList=/farm/shots.csv",
            "-p",
            "Shots=1-4,7",
            "-p",
            "OutputRoot=/farm/out",
            "-p",
            "DancelmDir=/farm/dancelm",
        ],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    assert "Total tasks: 5" in done.stdout and "'Shot' (5 total Tasks)" in done.stdout


def test_flamenco_job_type_compiles_to_one_batch_task_per_shot():
    node = shutil.which("node")
    if node is None:
        pytest.skip("node is not installed (the Flamenco job type is JavaScript)")
    # Flamenco's author API as its job compiler scripts use it, recorded instead of run.
    harness = """
const fs = require('fs');
const tasks = [];
global.author = {
  Task: (name, type) => { const t = {name, type, commands: [], deps: []};
    t.addCommand = c => t.commands.push(c); t.addDependency = d => t.deps.push(d.name); return t; },
  Command: (name, params) => ({name, params}),
};
global.print = () => {};
eval(fs.readFileSync(process.argv[1], 'utf8') +
  '\\nglobal.JOB_TYPE = JOB_TYPE; global.compileJob = compileJob;');
const job = {settings: {shot_list: '/farm/shots.csv', shots: '2-3,5', output_root: '/farm/out',
  model: '', dancelm_dir: '/farm/dancelm', python: 'python3'}, addTask: t => tasks.push(t)};
compileJob(job);
console.log(JSON.stringify({label: JOB_TYPE.label, keys: JOB_TYPE.settings.map(s => s.key),
  tasks}));
"""
    done = subprocess.run([node, "-e", harness, str(FLAMENCO)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    assert {"shot_list", "shots", "output_root", "model", "dancelm_dir"} <= set(out["keys"])
    assert [t["name"] for t in out["tasks"]] == ["shot-2", "shot-3", "shot-5"]
    cmd = out["tasks"][1]["commands"][0]
    assert cmd["name"] == "exec" and cmd["params"]["exe"] == "python3"
    assert cmd["params"]["args"] == [
        "/farm/dancelm/scripts/batch.py",
        "/farm/shots.csv",
        "--shot",
        "3",
        "--jobs",
        "1",
        "--output-root",
        "/farm/out",
        "--model",
        "",
        "--blender",
        "{blender}",
    ]
