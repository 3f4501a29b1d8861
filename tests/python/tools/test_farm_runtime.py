"""The farm runtime (dancelm_tools.farm: shot lists, shot runs, the batch) needs nothing but
the standard library: in a Python where torch and numpy cannot be imported, and with no
native module to be found, every one of its modules imports and scripts/batch.py checks a
shot list against a model file and prints each shot's command."""

import json
import os
import struct
import subprocess
import sys

from conftest import REPO_ROOT

import dancelm_native as dn

# Run in a fresh interpreter: any import of torch or numpy (or of their submodules) fails
# and is recorded; then every farm module is imported and batch.py --check runs.
BLOCKED_RUN = r"""
import importlib, importlib.abc, json, pkgutil, runpy, sys

BLOCKED = ("torch", "numpy")
attempts = []

class Blocker(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in BLOCKED:
            attempts.append(name)
            raise ImportError(f"{name} is blocked in this test")
        return None

sys.meta_path.insert(0, Blocker())
import dancelm_tools.farm as farm
modules = sorted(m.name for m in pkgutil.iter_modules(farm.__path__, "dancelm_tools.farm."))
for name in modules:
    importlib.import_module(name)
sys.argv = [sys.argv[1], *sys.argv[2:]]
try:
    runpy.run_path(sys.argv[0], run_name="__main__")
    code = 0
except SystemExit as e:
    code = e.code
loaded = sorted(n for n in sys.modules if n.split(".")[0] in BLOCKED)
print(json.dumps({"modules": modules, "code": code, "attempts": attempts, "loaded": loaded}))
"""


def header_only_model(path):
    """A safetensors file with a dancelm header and no tensors: what the shot-list checks
    read (the tokenizer spec's joints and conditions), without the weights."""
    spec = json.loads(dn.default_spec_json())
    spec["conditions"]["genre"] = ["none", "salsa"]
    header = json.dumps({"__metadata__": {"tokenizer": json.dumps(spec)}}).encode()
    path.write_bytes(struct.pack("<Q", len(header)) + header)
    return path


def test_batch_check_runs_without_torch_numpy_or_the_native_module(tmp_path):
    model = header_only_model(tmp_path / "header.safetensors")
    (tmp_path / "a.blend").write_bytes(b"BLENDER-v304")
    shots = tmp_path / "shots.csv"
    shots.write_text(
        "shot,blend,armature,frames,controlled,genre,seed,variations,bvh\n"
        'one,a.blend,Armature,12,"left_shoulder,left_elbow",salsa,3,2,one.bvh\n'
        "two,a.blend,Mixamo,6,,,,,\n"
    )
    env = {
        "PATH": os.environ["PATH"],
        "PYTHONPATH": str(REPO_ROOT / "scripts"),
        "DANCELM_BUILD_DIR": str(tmp_path / "no-build"),
    }
    done = subprocess.run(
        [
            sys.executable,
            "-c",
            BLOCKED_RUN,
            str(REPO_ROOT / "scripts" / "batch.py"),
            str(shots),
            "--check",
            "--model",
            str(model),
            "--blender",
            "blender",
        ],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=str(tmp_path),
        env=env,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    lines = done.stdout.splitlines()
    found = json.loads(lines[-1])
    assert found["modules"] == [
        "dancelm_tools.farm.batch",
        "dancelm_tools.farm.shot_list",
        "dancelm_tools.farm.shot_run",
    ]
    assert found["code"] == 0, done.stdout + done.stderr
    assert found["attempts"] == [] and found["loaded"] == []
    assert lines[0] == f"batch.py: {shots}: 2 shot(s), all rows valid"
    assert lines[1].startswith("one: blender --background ")
    assert "--genre salsa" in lines[1]


def test_a_bad_row_is_still_refused_without_them(tmp_path):
    """The checks themselves run there: an unknown genre for the model stops the batch."""
    model = header_only_model(tmp_path / "header.safetensors")
    (tmp_path / "a.blend").write_bytes(b"BLENDER-v304")
    shots = tmp_path / "shots.csv"
    shots.write_text("shot,blend,armature,frames,genre\none,a.blend,Armature,12,tango\n")
    env = {
        "PATH": os.environ["PATH"],
        "PYTHONPATH": str(REPO_ROOT / "scripts"),
        "DANCELM_BUILD_DIR": str(tmp_path / "no-build"),
    }
    done = subprocess.run(
        [
            sys.executable,
            "-c",
            BLOCKED_RUN,
            str(REPO_ROOT / "scripts" / "batch.py"),
            str(shots),
            "--check",
            "--model",
            str(model),
        ],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=str(tmp_path),
        env=env,
    )
    found = json.loads(done.stdout.splitlines()[-1])
    assert found["code"] == 2 and found["attempts"] == []
    assert "shots.csv, line 2, field 'genre': unknown genre 'tango'" in done.stderr
