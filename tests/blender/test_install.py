"""The zip installs with bpy.ops.preferences.addon_install and enables; the sidebar panel
and its sub-panels draw everything the issues list and its button runs the generation; a
run cancels."""

import pytest


def test_install_enable_panel_and_cancel(blender, addon_zip, tiny_model, tmp_path):
    r = blender.scenario(
        "install_panel", {"zip": str(addon_zip), "model": str(tiny_model)}, tmp_path
    )
    assert r["enabled"] and r["operator"] and r["panel"]
    assert r["native_in_addon"], "the native module must load from the add-on's own folder"
    assert r["rotation_modes_max_error"] < 1e-5  # Blender stores float32
    # Panel: the rig mapping and the model in one line each, range, frames, conditioning,
    # control by body part, variations and the button carrying them; sampling settings,
    # the model's details and the joint map in the sub-panels.
    assert "Rig: SMPL, 24/24 joints" in r["labels"]
    assert "Model: tiny.safetensors" in r["labels"]
    assert any("30 fps" in label for label in r["sub_labels"])
    assert any(label.startswith("SMPL: 24 of 24 joints") for label in r["sub_labels"])
    for prop in (
        "pin_armature",
        "use_scene_range",
        "frames",
        "dancer",
        "genre",
        "music",
        "group_left_arm",
        "left_elbow",
        "variations",
    ):
        assert prop in r["props"], prop
    for prop in (
        "temperature",
        "top_k",
        "top_p",
        "seed",
        "guidance",
        "guidance_from_model",
        "feet_on_floor",
        "show_mapping",
    ):
        assert prop in r["sub_props"], prop
    # One definition (core/params) for the panel and the operator: same defaults and labels,
    # the same limits (hard on the panel, soft on the operator). Top-p and top-k are off by
    # default, as in the native sampler and `dancelm generate`.
    params = r["params"]
    assert set(params) == {
        "frames",
        "temperature",
        "top_k",
        "top_p",
        "seed",
        "variations",
        "guidance",
        "feet_on_floor",
    }
    assert params["feet_on_floor"]["panel"][0] is True  # a checkbox, on by default
    for name, p in params.items():
        default, low, high, label = p["definition"]
        for side in ("panel", "operator"):
            assert p[side][0] == (default if isinstance(default, bool) else pytest.approx(default))
            assert p[side][3] == label, (name, side, p)
            if low is not None:
                assert p[side][1] == pytest.approx(low), (name, side, p)
            if high is not None:
                assert p[side][2] == pytest.approx(high), (name, side, p)
    assert params["top_p"]["panel"][0] == pytest.approx(1.0) and params["top_k"]["panel"][0] == 0
    assert r["condition_props"] == ["dancer", "genre", "music", "source"]
    assert r["button"]["armature"] == "Armature"
    assert r["button"]["controlled"] == "left_shoulder,left_elbow"
    assert r["button"]["genre"] == "salsa" and r["button"]["variations"] == 2
    assert r["button_ret"] == ["FINISHED"]
    assert r["button_actions"] == ["ArmatureAction.dancelm.s5.v1", "ArmatureAction.dancelm.s5.v2"]
    # Cancelling (what ESC does from the modal operator) raises Cancelled and changes nothing.
    assert r["cancel"] == "cancelled" and r["cancel_progress_calls"] == 2
    assert r["cancel_token"] == "cancelled"
    assert r["unchanged_after_cancel"]
    assert r["disabled_operator_gone"]
