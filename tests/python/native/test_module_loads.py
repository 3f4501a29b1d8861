"""The one build of dancelm_native loads in every Python that uses it: the test Python,
Debian's system Python (which Debian's Blender 3.4 runs), Blender 3.4 itself, and the bpy
module from PyPI (its own venv with numpy < 2)."""

import os
import pathlib
import shutil
import subprocess

import pytest

CHECK = (
    "import numpy as np, dancelm_native as dn; "
    "c = dn.Clip(30.0, np.zeros((2, 3)), np.zeros((2, 24, 3))); "
    "t = dn.Tokenizer(); print('ok', len(t.encode(c)), np.__version__)"
)


def run_check(cmd, build_dir):
    env = dict(os.environ, PYTHONPATH=str(build_dir))
    result = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr
    line = [s for s in result.stdout.splitlines() if s.startswith("ok ")]
    assert line, result.stdout + result.stderr
    assert line[0].split()[1] == str(5 + 2 * 44)
    return line[0]


def test_loads_in_debian_system_python(build_dir):
    if not pathlib.Path("/usr/bin/python3").exists():
        pytest.skip("no /usr/bin/python3 on this machine")
    run_check(["/usr/bin/python3", "-c", CHECK], build_dir)


def test_loads_in_blender_34(build_dir):
    if shutil.which("blender") is None:
        pytest.skip("Debian's blender is not installed (scripts/setup_env.sh installs it)")
    run_check(
        [
            "blender",
            "--background",
            "--factory-startup",
            "--python-exit-code",
            "1",
            "--python-expr",
            CHECK,  # Debian's Blender takes PYTHONPATH (run_check: the build folder)
        ],
        build_dir,
    )


def test_loads_beside_bpy_from_pypi(build_dir, repo_root):
    python = repo_root / ".venv-bpy" / "bin" / "python"
    if not python.exists():
        pytest.skip("the bpy venv .venv-bpy is missing (scripts/setup_env.sh creates it)")
    out = run_check([str(python), "-c", "import bpy; " + CHECK], build_dir)
    assert out.split()[2].startswith("1."), "bpy's venv should hold numpy 1.x"
