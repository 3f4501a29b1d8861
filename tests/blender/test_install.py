"""The zip installs with bpy.ops.preferences.addon_install and enables; the sidebar panel
draws everything the issue lists and its button runs the operator; a run cancels."""


def test_install_enable_panel_and_cancel(blender, addon_zip, tiny_model, tmp_path):
    r = blender.scenario("install_panel", {"zip": str(addon_zip), "model": str(tiny_model)}, tmp_path)
    assert r["enabled"] and r["operator"] and r["panel"]
    assert r["native_in_addon"], "the native module must load from the add-on's own folder"
    assert r["rotation_modes_max_error"] < 1e-5  # Blender stores float32
    # Panel: rig mapping per joint, model info, range, frames, conditioning, controlled joints,
    # sampling settings and the button carrying them.
    assert any(label.startswith("Rig: SMPL: 24 of 24 joints") for label in r["labels"])
    assert any(label.startswith("Model: tiny.safetensors") for label in r["labels"])
    assert any("30 fps" in label for label in r["labels"])
    for prop in ("armature", "use_scene_range", "frames", "dancer", "genre", "music", "left_elbow",
                 "temperature", "top_p", "seed", "variations"):
        assert prop in r["props"], prop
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
