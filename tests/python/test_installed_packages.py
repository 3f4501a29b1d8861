"""dancelm_tools (scripts/pyproject.toml) and the add-on's package dancelm (addon/
pyproject.toml) are installed into .venv in editable mode (scripts/setup_env.sh): a Python
started in another folder, with no PYTHONPATH, imports them from a checkout's own files."""

import json
import os
import subprocess
import sys

import pytest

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
