"""Shared pytest set-up: the native module from the build folder, the scripts folder, the
add-on folder (its bpy-free dancelm.core), and the real data in ../shared/data (tests that
need it skip with the reason when absent)."""

import os
import pathlib
import sys

import pytest

REPO_ROOT = pathlib.Path(__file__).resolve().parents[2]
BUILD_DIR = pathlib.Path(os.environ.get("DANCELM_BUILD_DIR", REPO_ROOT / "build"))
SHARED_DATA = pathlib.Path(
    os.environ.get("DANCELM_SHARED_DATA", REPO_ROOT.parent / "shared" / "data")
)
FIXTURES = REPO_ROOT / "tests" / "fixtures"

for path in (BUILD_DIR, REPO_ROOT / "scripts", REPO_ROOT / "addon"):  # addon: dancelm.core
    if str(path) not in sys.path:
        sys.path.insert(0, str(path))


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
