"""dancelm_tools (scripts/pyproject.toml) and the add-on's package dancelm (addon/
pyproject.toml) are installed into .venv in editable mode (scripts/setup_env.sh): a Python
started in another folder, with no PYTHONPATH, imports them from a checkout's own files."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import REPO_ROOT

REPORT = """
import importlib.metadata, importlib.util, json, sys
dist = importlib.metadata.distribution(sys.argv[1])
print(json.dumps({
    "direct_url": json.loads(dist.read_text("direct_url.json")),
    "origin": importlib.util.find_spec(sys.argv[2]).origin,
}))
"""


@pytest.mark.parametrize(
    "distribution, package, project",
    [("dancelm-tools", "dancelm_tools", "scripts"), ("dancelm-addon", "dancelm", "addon")],
)
def test_installed_in_editable_mode(distribution, package, project):
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    done = subprocess.run(
        [sys.executable, "-c", REPORT, distribution, package],
        capture_output=True,
        text=True,
        timeout=60,
        cwd="/",
        env=env,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    found = json.loads(done.stdout)
    assert found["direct_url"]["dir_info"] == {"editable": True}
    url = found["direct_url"]["url"]
    assert url.startswith("file://") and url.endswith(f"/{project}"), url
    # The editable install points at a checkout (this one, or another sharing this .venv:
    # scripts/setup_env.sh then puts this checkout's folder first on PYTHONPATH) and imports
    # its package's own files, with the layout this checkout has.
    checkout = os.path.dirname(url[len("file://") :])
    assert found["origin"] == os.path.join(checkout, project, package, "__init__.py")
    assert os.path.isfile(found["origin"])


def test_imports_nothing_from_the_scripts_folder_but_the_package():
    """The editable install maps the package names only: the thin commands beside the
    package in scripts/ (train.py, batch.py, ...) do not become importable modules."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    done = subprocess.run(
        [sys.executable, "-c", "import dancelm_tools, batch"],
        capture_output=True,
        text=True,
        timeout=60,
        cwd="/",
        env=env,
    )
    assert done.returncode != 0
    assert "No module named 'batch'" in done.stderr


def test_only_the_blender_loader_edits_sys_path():
    """Everything imports by package name; the one sys.path edit is the Blender loader's,
    for Blender's own Python (scripts/blender/blender_addon.py)."""
    root = REPO_ROOT
    edit = re.compile(r"sys\.path\.(insert|append|extend|remove)\(|sys\.path(\[[^]]*\])? *\+?= ")
    found = [
        f"{path.relative_to(root)}:{number}"
        for folder in ("scripts", "tests", "addon")
        for path in sorted((root / folder).rglob("*.py"))
        if "__pycache__" not in path.parts
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
        if edit.search(line) and path != Path(__file__)
    ]
    loader = "scripts/blender/blender_addon.py"
    assert found and {f.split(":")[0] for f in found} == {loader}, found
