"""Generation on an SMPL-named rig with the left arm controlled, at scene fps 24 and 30
(the model runs at 30): new actions with keys on every mapped bone over the generated
range, controlled joints exactly as keyed (to float precision), the source action
and the prompt's frames untouched, undo back to the exact previous state."""

import pytest

FRAMES = 48


@pytest.mark.parametrize("fps", [24, 30])
def test_generate_continuation(blender, addon_zip, tiny_model, tmp_path, fps):
    bvh = tmp_path / "generated.bvh"
    r = blender.scenario(
        "generate_smpl",
        {
            "zip": str(addon_zip),
            "model": str(tiny_model),
            "fps": fps,
            "frames": FRAMES,
            "variations": 2,
            "bvh": str(bvh),
        },
        tmp_path,
    )
    assert r["ret"] == ["FINISHED"]
    names = ["ArmatureAction.dancelm.s3.v1", "ArmatureAction.dancelm.s3.v2"]
    assert r["actions"] == ["ArmatureAction"] + names
    assert r["assigned"] == names[0]
    assert all(r["fake_users"][n] for n in names)
    assert r["metadata"]["generated"] == [25, 24 + FRAMES]
    assert r["metadata"]["genre"] == "salsa"

    assert r["mapped_bones"] == 24
    assert r["missing_keys"] == []
    for joint, e in r["controlled"].items():
        # Exactly as keyed: the model sees their tokens, but the keys written are
        # the animator's own values, to float precision, at scene fps 24 as at 30 (where
        # the model's 30 fps grid is resampled), in the bone's own rotation mode.
        assert e["keys_max_abs_diff"] < 1e-6, (joint, e)
        assert e["max_deg"] < 1e-3, (joint, e)
    assert r["right_knee_max_change_deg"] > 1.0, "uncontrolled joints must be generated"
    assert r["source_unchanged"]
    assert r["prompt_max_change"] < 1e-6
    assert r["quaternion_flips"] == 0

    assert r["after_undo_action"] == "ArmatureAction"
    assert r["after_undo_actions"] == ["ArmatureAction"]
    assert r["after_undo_source_unchanged"]

    for path in (bvh, bvh.with_name("generated.v2.bvh")):
        text = path.read_text()
        assert text.startswith("HIERARCHY")
        assert f"Frames: {FRAMES}" in text
