"""The layout of scripts/: no script reaches into tests/, the headless batch's old path
still runs it (scripts/generate.py -> scripts/blender/generate.py), and the thin commands
run as `python scripts/X.py` with only the native module on PYTHONPATH."""

import ast
import os
import pathlib
import subprocess
import sys
import textwrap

import pytest
from conftest import BUILD_DIR, REPO_ROOT

SCRIPTS = REPO_ROOT / "scripts"
BPY_PYTHON = REPO_ROOT / ".venv-bpy" / "bin" / "python"
# Earlier documents promise `scripts/generate.py`; the other Blender scripts live only in
# scripts/blender/.
FORWARDED = ("generate",)


def python_files(folder: pathlib.Path) -> list:
    return sorted(p for p in folder.rglob("*.py") if "__pycache__" not in p.parts)


def test_no_script_imports_from_tests():
    test_modules = {p.stem for p in python_files(REPO_ROOT / "tests")}
    problems = []
    for path in python_files(SCRIPTS):
        text = path.read_text(encoding="utf-8")
        for number, line in enumerate(text.splitlines(), 1):
            if "sys.path" in line and "tests" in line:
                problems.append(f"{path.relative_to(REPO_ROOT)}:{number}: {line.strip()}")
        for node in ast.walk(ast.parse(text)):
            names = (
                [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else [node.module or ""]
                if isinstance(node, ast.ImportFrom) and not node.level
                else []
            )
            for name in names:
                if name.split(".")[0] in test_modules:
                    problems.append(f"{path.relative_to(REPO_ROOT)}:{node.lineno}: imports {name}")
    assert not problems, "\n".join(problems)


def test_old_blender_paths_forward_to_scripts_blender():
    forwarders = sorted(p.stem for p in SCRIPTS.glob("*.py") if "runpy" in p.read_text("utf-8"))
    assert forwarders == sorted(FORWARDED)
    for name in FORWARDED:
        assert (SCRIPTS / "blender" / f"{name}.py").is_file()
        assert f'"blender", "{name}.py"' in (SCRIPTS / f"{name}.py").read_text(encoding="utf-8")
    if not BPY_PYTHON.exists():
        pytest.skip("the bpy venv .venv-bpy is missing (scripts/setup_env.sh creates it)")
    # One Python with the bpy module runs every old path with --help: each must reach its
    # own argument parser in scripts/blender/ (which exits 0 after printing its usage).
    code = textwrap.dedent("""
        import contextlib, io, runpy, sys
        for path in sys.argv[1:]:
            sys.argv = [path, "--help"]
            out = io.StringIO()
            with contextlib.redirect_stdout(out):
                try:
                    runpy.run_path(path, run_name="__main__")
                    code = None
                except SystemExit as e:
                    code = e.code
            print(path, code, out.getvalue().startswith("usage:"))
    """)
    paths = [str(SCRIPTS / f"{n}.py") for n in FORWARDED]
    done = subprocess.run(
        [str(BPY_PYTHON), "-c", code, *paths],
        capture_output=True,
        text=True,
        timeout=300,
        env=dict(os.environ, PYTHONPATH=str(BUILD_DIR)),
    )
    assert done.returncode == 0, done.stderr[-3000:]
    results = [line.split() for line in done.stdout.splitlines() if line.startswith(str(SCRIPTS))]
    assert results == [[str(SCRIPTS / f"{n}.py"), "0", "True"] for n in FORWARDED], done.stdout


@pytest.mark.parametrize(
    "command",
    [
        "prepare_data",
        "train",
        "evaluate",
        "make_model",
        "package_addon",
        "batch",
        "bench_sampler",
        "bench_frame_sampler",
        "bench_train",
    ],
)
def test_thin_commands_run_without_scripts_on_pythonpath(command):
    done = subprocess.run(
        [sys.executable, str(SCRIPTS / f"{command}.py"), "--help"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd="/",
        env=dict(os.environ, PYTHONPATH=str(BUILD_DIR)),
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.startswith(f"usage: {command}.py")
