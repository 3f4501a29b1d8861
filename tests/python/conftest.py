"""Shared pytest set-up: the build folder, the fixtures and the real data in ../shared/data
(tests that need it skip with the reason when absent). What the tests import comes from the
environment that scripts/setup_env.sh makes: dancelm_native from the build folder on
PYTHONPATH, dancelm_tools and the add-on's bpy-free dancelm.core installed into .venv (the
thin commands in scripts/, which some tests import by name, are on pytest's `pythonpath`,
pyproject.toml)."""

import importlib.util
import os
import pathlib

import pytest

REPO_ROOT = pathlib.Path(__file__).resolve().parents[2]
BUILD_DIR = pathlib.Path(os.environ.get("DANCELM_BUILD_DIR", REPO_ROOT / "build"))
SHARED_DATA = pathlib.Path(
    os.environ.get("DANCELM_SHARED_DATA", REPO_ROOT.parent / "shared" / "data")
)
FIXTURES = REPO_ROOT / "tests" / "fixtures"

if importlib.util.find_spec("dancelm_native") is None:
    raise pytest.UsageError(
        f"dancelm_native is not importable: put its build folder on PYTHONPATH "
        f"(PYTHONPATH={BUILD_DIR}; `source scripts/setup_env.sh` does)"
    )


@pytest.fixture(scope="session")
def repo_root():
    return REPO_ROOT


@pytest.fixture(scope="session")
def build_dir():
    return BUILD_DIR


@pytest.fixture(scope="session")
def fixtures_dir():
    return FIXTURES


@pytest.fixture(scope="session")
def shared_data():
    """The real motion-capture folder, or a skip that says why."""
    if not (SHARED_DATA / "cmu").is_dir():
        pytest.skip(f"real mocap not found at {SHARED_DATA} (set DANCELM_SHARED_DATA)")
    return SHARED_DATA


@pytest.fixture(scope="session")
def dancelm_cli():
    exe = BUILD_DIR / "dancelm"
    if not exe.exists():
        pytest.fail(f"the dancelm CLI is not built at {exe}: run scripts/test.sh")
    return exe


def pytest_collection_modifyitems(items):
    """Tests marked after_librosa_warmup run last: scripts/test.sh compiles librosa's numba
    functions into numba's cache in the background meanwhile, and two processes compiling
    into that cache at once crashed one of them (a segmentation fault in the tracker)."""
    items.sort(key=lambda item: item.get_closest_marker("after_librosa_warmup") is not None)
