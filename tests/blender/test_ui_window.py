"""A real click in a real Blender window (Blender 3.4 under Xvfb; Blender as a Python module
has no window): scripts/blender/sidebar_screenshots.py opens the demo scene, switches the sidebar to
the DanceLM tab, clicks Generate (the modal run with its background thread and timer),
checks the timeline and the variations, then cancels a second run with ESC."""

import json
import shutil

import pytest
from conftest import REPO, Blender

BLENDER_SCRIPTS = REPO / "scripts" / "blender"

FRAMES = 24


def test_a_click_in_a_window_runs_modally_and_esc_cancels(native_library, tiny_model, tmp_path):
    b = Blender("blender-3.4")
    why = b.available() or ("" if shutil.which("xvfb-run") else "xvfb-run is not installed")
    if why:
        pytest.skip(why)
    home = tmp_path / "home"
    scene = tmp_path / "scene.blend"
    done = b.run(b.command(BLENDER_SCRIPTS / "demo_scene.py", "--out", str(scene)), home)
    assert done.returncode == 0, done.stderr[-2000:]
    report = tmp_path / "report.json"
    cmd = [
        "xvfb-run",
        "-a",
        "-s",
        "-screen 0 1280x1200x24",
        "blender",
        "--factory-startup",
        "--enable-event-simulate",
        str(scene),
        "--python",
        str(BLENDER_SCRIPTS / "sidebar_screenshots.py"),
        "--",
        "--out-dir",
        str(tmp_path / "shots"),
        "--model",
        str(tiny_model),
        "--frames",
        str(FRAMES),
        "--report",
        str(report),
        "--escape-run",
    ]
    done = b.run(cmd, home)
    assert report.exists(), (
        f"no report; exit {done.returncode}\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
    )
    r = json.loads(report.read_text())
    assert "error" not in r, r["error"]
    assert r["region_width"] == 220, "the sidebar at its default width (72 dpi)"
    assert r["controlled"] == [
        "left_elbow",
        "left_shoulder",
        "right_elbow",
        "right_shoulder",
    ]  # "Keyed bones"
    assert r["click"] == ["RUNNING_MODAL"] and r["running_after_click"]
    assert r["before"] == [1, 60, 1]
    assert r["after"] == [1, 60 + FRAMES, 61], (
        "end frame at the continuation's end, current frame on its first"
    )
    assert r["listed"] == ["SMPLAction.dancelm.s3.v1", "SMPLAction.dancelm.s3.v2"]
    assert r["assigned"] == "SMPLAction.dancelm.s3.v1"
    # ESC during the second run: no new action, the range and frame as they were.
    assert r["escape_click"] == ["RUNNING_MODAL"]
    assert r["escape_actions_after"] == r["escape_actions_before"]
    assert r["escape_range_after"] == r["escape_range_before"] == [60 + FRAMES, 61]
    for name in ("sidebar", "sidebar-after"):
        png = tmp_path / "shots" / f"{name}-blender-3.4.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", png
