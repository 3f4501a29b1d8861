"""scripts/blender/demo_scene.py, the demo's scene: the prompt is a real CMU dance take retargeted
onto the SMPL rig with the add-on's rig_io (the take's joint rotations come back from the
keys), turned to face the camera and moved over the origin, followed by the hand-keyed arm
gesture; without a take, the rest pose, and the log says so."""

import os
from pathlib import Path

import pytest
from conftest import REPO

SHARED_DATA = Path(os.environ.get("DANCELM_SHARED_DATA", REPO.parent / "shared" / "data"))
TAKE = SHARED_DATA / "cmu" / "60_13_scaled.bvh"
ARMS = ("left_shoulder", "right_shoulder", "left_elbow", "right_elbow")


def test_demo_scene_prompt_is_the_take(blender, native_library, tmp_path):
    if not TAKE.exists():
        pytest.skip(f"real mocap not found at {TAKE} (set DANCELM_SHARED_DATA)")
    r = blender.scenario(
        "demo_scene_check",
        {"out": str(tmp_path / "scene.blend"), "take": str(TAKE), "take_start": 4.0},
        tmp_path,
    )
    assert r["code"] == 0, r["log"]
    assert "60_13_scaled.bvh from 4 s" in r["log"]
    assert r["scene_range"] == [1, 60]
    # Every joint's rotation is the take's (write and read back through rig_io), the root
    # keeps the take's height, starts over the origin and faces the camera on average.
    for joint, error in r["max_joint_error_deg"].items():
        assert error < 0.05, (joint, error)
    assert r["root_height_error"] < 1e-4
    assert max(abs(v) for v in r["root_start_horizontal"]) < 1e-6
    assert abs(r["mean_heading_deg"]) < 1e-3
    # Real motion, not a rest pose: the legs and spine move over the prompt.
    for joint in ("left_hip", "right_knee", "spine3"):
        assert r["prompt_motion_deg"][joint] > 5.0, (joint, r["prompt_motion_deg"][joint])
    # The gesture's keys go on to the end, and turn smoothly out of the take's last pose.
    for arm in ARMS:
        assert r["last_key"][arm] == 120, (arm, r["last_key"])
        assert r["arm_max_step_deg"][arm] < 15.0, (arm, r["arm_max_step_deg"])


def test_demo_scene_without_a_take_is_the_rest_pose(blender, native_library, tmp_path):
    r = blender.scenario("demo_scene_check", {"out": str(tmp_path / "scene.blend")}, tmp_path)
    assert r["code"] == 0, r["log"]
    assert "prompt 1-60: the rest pose" in r["log"]
    assert sorted(r["keyed_bones"]) == sorted(ARMS)
    assert r["prompt_motion_deg"]["left_knee"] == 0.0


def test_demo_scene_missing_take(blender, native_library, tmp_path):
    missing = tmp_path / "nowhere.bvh"
    r = blender.scenario(
        "demo_scene_check", {"out": str(tmp_path / "scene.blend"), "take": str(missing)}, tmp_path
    )
    assert r["code"] == 2
    assert f"--take: no such file '{missing}'" in r["log"]
    assert not (tmp_path / "scene.blend").exists()
