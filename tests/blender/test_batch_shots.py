"""scripts/batch.py over a shot list in real headless Blender (both Blenders), and the Open
Job Description template run by the local runner (`openjd run`):

- three shots over scenes the test builds: an SMPL-named rig, a Mixamo-named rig, and a
  shot whose controlled joint has no keys. Two succeed, the third fails with its reason
  and its log; the summary says so; a rerun skips the two done shots.
- a batch stopped mid-shot (Ctrl+C, then kill -9 of the whole process group) leaves no
  file under a final name; the rerun finishes the shot.
- two shots of a shot list through `openjd run` of farm/openjd/dancelm_shots.yaml.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import BPY_PYTHON, REPO

BATCH = REPO / "scripts" / "batch.py"
TEMPLATE = REPO / "farm" / "openjd" / "dancelm_shots.yaml"
FRAMES = 12
_scenes: dict = {}


def blender_exe(blender) -> str:
    return "blender" if blender.name == "blender-3.4" else str(BPY_PYTHON)


def batch(blender, home: Path, shots: Path, *args, timeout=300) -> subprocess.CompletedProcess:
    return blender.run(
        [sys.executable, str(BATCH), str(shots), "--blender", blender_exe(blender), *args],
        home,
        timeout=timeout,
    )


@pytest.fixture
def scenes(blender, addon_zip, tmp_path_factory) -> dict:
    """The two scenes (and the Blender user folder with the add-on installed), once per Blender."""
    if blender.name not in _scenes:
        folder = tmp_path_factory.mktemp(f"shots-{blender.name}")
        r = blender.scenario(
            "make_shot_scenes",
            {
                "zip": str(addon_zip),
                "smpl": str(folder / "smpl.blend"),
                "mixamo": str(folder / "mixamo.blend"),
            },
            folder,
        )
        r["home"] = folder / f"home-{blender.name}"
        r["folder"] = folder
        _scenes[blender.name] = r
    return _scenes[blender.name]


def write_csv(path: Path, rows: list) -> Path:
    fields = list(dict.fromkeys(k for r in rows for k in r))
    lines = [",".join(fields)]
    for r in rows:
        lines.append(
            ",".join(f'"{r[f]}"' if "," in str(r.get(f, "")) else str(r.get(f, "")) for f in fields)
        )
    path.write_text("\n".join(lines) + "\n")
    return path


def partial_files(folder: Path) -> list:
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if ".part" in p.name)


def test_three_shots_two_succeed_one_fails_and_rerun_skips(blender, scenes, tiny_model, tmp_path):
    out = tmp_path / "out"
    shots = write_csv(
        tmp_path / "shots.csv",
        [
            {
                "shot": "smpl_arm",
                "blend": scenes["smpl"]["blend"],
                "armature": "Armature",
                "frames": FRAMES,
                "controlled": "left_shoulder,left_elbow",
                "genre": "salsa",
                "seed": 3,
                "variations": 2,
                "model": str(tiny_model),
                "out": "smpl/smpl_arm.blend",
                "bvh": "smpl/smpl_arm.bvh",
            },
            {
                "shot": "mixamo_elbow",
                "blend": scenes["mixamo"]["blend"],
                "armature": "Mixamo",
                "frames": FRAMES,
                "prompt_start": 1,
                "prompt_end": 20,
                "controlled": "left_elbow",
                "genre": "hiphop",
                "dancer": "d02",
                "seed": 1,
                "bvh": "mixamo_elbow.bvh",
            },
            # right_knee is a joint the model generates, but the scene never keys it.
            {
                "shot": "unkeyed_knee",
                "blend": scenes["smpl"]["blend"],
                "armature": "Armature",
                "frames": FRAMES,
                "controlled": "right_knee",
            },
        ],
    )
    done = batch(
        blender,
        scenes["home"],
        shots,
        "--jobs",
        "2",
        "--output-root",
        str(out),
        "--model",
        str(tiny_model),
    )
    log = done.stdout + done.stderr
    assert done.returncode == 1, log[-4000:]
    lines = done.stdout.splitlines()
    assert any(
        re.match(r"\[\d/3\] smpl_arm ok: 12 frames x 2 in [\d.]+ s \([\d.]+ frames/s\)", ln)
        for ln in lines
    ), log
    assert any(re.match(r"\[\d/3\] mixamo_elbow ok: 12 frames x 1", ln) for ln in lines), log
    reason = (
        "controlled joint 'right_knee': bone 'right_knee' has no rotation keys "
        "in action 'ArmatureAction'"
    )
    failed = [ln for ln in lines if ln.startswith("[") and "unkeyed_knee FAILED: " in ln]
    assert len(failed) == 1 and reason in failed[0], log
    # The summary table: a row per shot with its status, figures and outputs, or its reason and log.
    table = lines[lines.index(next(ln for ln in lines if ln.startswith("shot "))) :]
    assert table[0].split() == ["shot", "status", "generation", "frames/s", "wall", "outputs"]
    rows = {ln.split()[0]: ln for ln in table[1:4]}
    assert rows["smpl_arm"].split()[1] == "ok" and "smpl_arm.v2.bvh" in rows["smpl_arm"]
    assert re.search(r"ok\s+[\d.]+ s\s+[\d.]+\s+[\d.]+ s", rows["mixamo_elbow"]), rows[
        "mixamo_elbow"
    ]
    assert rows["unkeyed_knee"].split()[1] == "FAILED" and reason in rows["unkeyed_knee"]
    log_file = out / "logs" / "unkeyed_knee.log"
    assert f"log: {log_file}" in rows["unkeyed_knee"] and reason in log_file.read_text()
    assert table[4] == "3 shots: 2 ok, 1 failed"

    written = [
        out / "smpl" / "smpl_arm.blend",
        out / "smpl" / "smpl_arm.bvh",
        out / "smpl" / "smpl_arm.v2.bvh",
        out / "mixamo_elbow.blend",
        out / "mixamo_elbow.bvh",
    ]
    for path in written:
        assert path.is_file() and path.stat().st_size > 0, path
    for bvh in written[1:3] + written[4:]:
        assert bvh.read_text().startswith("HIERARCHY") and f"Frames: {FRAMES}" in bvh.read_text(), (
            bvh
        )
    assert not (out / "unkeyed_knee.blend").exists()
    assert partial_files(out) == []
    record = json.loads((out / "smpl" / "smpl_arm.blend.done.json").read_text())
    assert record["shot"] == "smpl_arm" and record["generated"] == [25, 36]
    assert record["outputs"] == [str(p) for p in written[:3]]

    # The .blend files hold the continuation the rows asked for, on each rig.
    r = blender.scenario(
        "inspect_shots",
        {
            "blends": {
                "smpl_arm": [str(written[0]), "Armature"],
                "mixamo_elbow": [str(written[3]), "Mixamo"],
            }
        },
        tmp_path,
    )
    smpl, mix = r["smpl_arm"], r["mixamo_elbow"]
    assert smpl["assigned"] == "ArmatureAction.dancelm.s3.v1"
    assert "ArmatureAction.dancelm.s3.v2" in smpl["actions"]
    assert smpl["metadata"]["generated"] == [25, 36] and smpl["metadata"]["genre"] == "salsa"
    assert smpl["metadata"]["controlled"] == "left_shoulder,left_elbow"
    assert mix["assigned"] == "Mixamo.prompt.dancelm.s1.v1"
    assert mix["metadata"]["prompt"] == [1, 20] and mix["metadata"]["generated"] == [21, 32]
    assert (
        mix["metadata"]["rig"].startswith("Mixamo: 24 of 24") and mix["metadata"]["dancer"] == "d02"
    )

    # A rerun skips the two done shots (their files untouched) and tries the failed one again.
    stamps = {p: p.stat().st_mtime_ns for p in written}
    again = batch(
        blender,
        scenes["home"],
        shots,
        "--jobs",
        "2",
        "--output-root",
        str(out),
        "--model",
        str(tiny_model),
    )
    assert again.returncode == 1, again.stdout[-3000:] + again.stderr[-3000:]
    assert re.search(r"\[\d/3\] smpl_arm skipped: outputs up to date", again.stdout), again.stdout
    assert re.search(r"\[\d/3\] mixamo_elbow skipped: outputs up to date", again.stdout), (
        again.stdout
    )
    assert "[start] unkeyed_knee" in again.stdout and "[start] smpl_arm" not in again.stdout
    assert "3 shots: 0 ok, 2 skipped, 1 failed" in again.stdout
    assert {p: p.stat().st_mtime_ns for p in written} == stamps


def wait_for(predicate, process, timeout: float, what: str):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        if process.poll() is not None:
            pytest.fail(
                f"the batch ended (exit code {process.returncode}) before {what}:\n"
                f"{process.stdout.read()[-3000:]}"
            )
        time.sleep(0.02)
    pytest.fail(f"timed out waiting for {what}")


def test_stopped_or_killed_batch_leaves_no_final_named_partial_output(
    blender, scenes, tiny_model, tmp_path
):
    if blender.name != "blender-3.4":
        pytest.skip(
            "one Blender is enough: the temporary names are generate.py's, the same in both"
        )
    out = tmp_path / "out"
    shots = write_csv(
        tmp_path / "shots.csv",
        [
            {
                "shot": "with_preview",
                "blend": scenes["smpl"]["blend"],
                "armature": "Armature",
                "frames": FRAMES,
                "controlled": "left_elbow",
                "bvh": "with_preview.bvh",
                "preview": "with_preview.mp4",
                "preview_size": "64x48",
            }
        ],
    )
    finals = [
        out / "with_preview.blend",
        out / "with_preview.bvh",
        out / "with_preview.mp4",
        out / "with_preview.blend.done.json",
    ]
    cmd = [
        sys.executable,
        str(BATCH),
        str(shots),
        "--blender",
        blender_exe(blender),
        "--output-root",
        str(out),
        "--model",
        str(tiny_model),
    ]
    env = blender.env(scenes["home"])

    for how in (signal.SIGINT, signal.SIGKILL):
        # The .blend's temporary file appears once the motion is generated; the preview
        # renders after it: a stop then is mid-shot, with every output still temporary.
        p = subprocess.Popen(
            cmd,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
        )
        try:
            wait_for(
                lambda: (out / "with_preview.blend.part.blend").exists(),
                p,
                300,
                "the shot's temporary .blend",
            )
            os.killpg(p.pid, how)
            output, _ = p.communicate(timeout=60)
        finally:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
        assert [f for f in finals if f.exists()] == [], (how, output[-3000:])
        if (
            how == signal.SIGINT
        ):  # Ctrl+C: the batch ends its shot, removes its partial files, reports
            assert p.returncode == 130, output[-3000:]
            assert re.search(r"with_preview\s+interrupted", output), output[-3000:]
            assert partial_files(out) == [], output[-3000:]
        else:  # killed with everything: only temporary names are left
            assert "with_preview.blend.part.blend" in partial_files(out)

    done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert "1 shot: 1 ok, 0 failed" in done.stdout
    assert all(f.is_file() for f in finals)
    assert finals[2].read_bytes()[4:8] == b"ftyp"
    assert partial_files(out) == []


def openjd_executable() -> str:
    exe = Path(sys.executable).parent / "openjd"
    return str(exe) if exe.exists() else (shutil.which("openjd") or "")


def test_openjd_template_runs_two_shots_locally(blender, scenes, tiny_model, tmp_path):
    if blender.name != "blender-3.4":
        pytest.skip(
            "the farm template runs the blender executable; bpy is covered by the batch tests"
        )
    openjd = openjd_executable()
    if not openjd:
        pytest.skip("openjd is not installed (pip install -r requirements.txt)")
    out = tmp_path / "farm-out"
    shots = write_csv(
        tmp_path / "farm.csv",
        [
            {
                "shot": f"farm{k}",
                "blend": scenes["smpl"]["blend"],
                "armature": "Armature",
                "frames": 6,
                "controlled": "left_elbow",
                "seed": k,
                "bvh": f"farm{k}.bvh",
            }
            for k in (1, 2, 3)
        ],
    )
    cmd = [
        openjd,
        "run",
        str(TEMPLATE),
        "--step",
        "Shot",
        "-p",
        f"ShotList={shots}",
        "-p",
        "Shots=1-2",
        "-p",
        f"OutputRoot={out}",
        "-p",
        f"Model={tiny_model}",
        "-p",
        f"DancelmDir={REPO}",
        "-p",
        f"Python={sys.executable}",
        "-p",
        "Blender=blender",
    ]
    done = blender.run(cmd, scenes["home"], timeout=300)
    log = done.stdout[-4000:] + done.stderr[-2000:]
    assert done.returncode == 0, log
    for k in (1, 2):
        assert (out / f"farm{k}.blend").is_file() and (out / f"farm{k}.bvh").is_file(), log
        record = json.loads((out / f"farm{k}.blend.done.json").read_text())
        assert record["generated"] == [25, 30] and record["settings"]["seed"] == k
    assert not (out / "farm3.blend").exists()
    assert partial_files(out) == []
