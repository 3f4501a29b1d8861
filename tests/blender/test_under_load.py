"""The operator under load, headless (scenarios/under_load.py): the result is written in
steps that the modal operator spreads over its timer's ticks, a cancel while writing or
while the sampler refills its window loses nothing, and an unwritable bvh_out is refused
before the work. The full size (64 variations x 3,000 frames) is a benchmark:
scripts/blender/bench_blender.py --load."""

import subprocess
import sys

import pytest
from conftest import REPO, _native_env


@pytest.fixture(scope="module")
def frame_model(native_library, tmp_path_factory):
    """A random frame-tiny model (a 32-frame window: the prompt refills it)."""
    path = tmp_path_factory.mktemp("frame") / "frame-tiny.safetensors"
    cmd = [sys.executable, str(REPO / "scripts" / "make_model.py"), "--config", "frame-tiny"]
    done = subprocess.run(
        cmd + ["--seed", "2", "--out", str(path)], env=_native_env(), capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    return path


def test_written_in_steps_and_cancels_lose_nothing(blender, addon_zip, frame_model, tmp_path):
    r = blender.scenario("under_load", {"zip": str(addon_zip), "model": str(frame_model)}, tmp_path)
    assert r["steps"] == [["preparing", k, 3] for k in (1, 2, 3)] + [
        ["writing keys", k, 3] for k in (1, 2)
    ]
    assert r["same_keys_in_steps"] and r["assigned_first"]
    # With 100 keys a step, each variation's keys (some 1,000) take several steps.
    few = r["steps_few_keys"]
    for k in (0, 1, 2):
        assert few.count(["writing keys", k, 3]) >= 3, few
    assert few[:3] == [["preparing", k, 3] for k in (1, 2, 3)]
    assert r["same_keys_few_keys"]
    assert r["closed_after"][-1] == ["writing keys", 1, 3]
    assert r["actions_after_close"] and r["action_kept"]
    assert r["refill_cancel"] == "cancelled"
    assert r["refill_calls"] == [0]  # the refill's first chunk reported, no frame done
    assert "it is a folder, not a file name" in r["bvh_out_folder"]
    assert "out.bvh" in r["bvh_out_folder"]
