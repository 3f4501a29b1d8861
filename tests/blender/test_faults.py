"""Faults in "Generate continuation" lose nothing (scenarios/faults.py): an exception at each
stage leaves the scene and its actions exactly as they were with at most one undo step,
cancelling at random points changes nothing, a second run while one is in flight is refused
without disturbing the first, and a broken model file in the preferences shows its error in
the panel while Blender keeps working."""


def test_faults_lose_nothing(blender, addon_zip, tiny_model, tmp_path):
    r = blender.scenario(
        "faults", {"zip": str(addon_zip), "model": str(tiny_model), "seed": 13}, tmp_path
    )

    for stage, outcome in r["faults"].items():
        assert outcome["raised"], f"{stage}: the injected fault was not reported ({outcome})"
        assert "injected fault: " + stage in outcome["message"], f"{stage}: {outcome['message']}"
        assert outcome["unchanged"], (
            f"{stage}: the scene or its actions changed: {outcome['changes']}"
        )
        assert outcome["undo_steps"] <= 1, f"{stage}: {outcome['undo_steps']} undo steps"
    assert r["left_no_action"] == ["ArmatureAction"]

    for c in r["cancels"]:
        assert c["unchanged"], c
    assert any(c["outcome"] == "cancelled" for c in r["cancels"][:4])
    assert r["same_motion_after_cancels"]

    for how, outcome in r["second_while_running"].items():
        assert outcome["refused"], f"{how}: a second run started while one was running ({outcome})"
        assert "already running" in outcome["message"], outcome["message"]
        assert outcome["unchanged"], how
    assert r["first_result_as_if_alone"]
    assert len(r["first_actions"]) == 2

    reasons = {
        "truncated.safetensors": "truncated",
        "truncated_header.safetensors": "header",
        "garbage.safetensors": "header",
        "empty.safetensors": "shorter than the 8-byte header",
        "claims_a_trillion.safetensors": "claims",
    }
    for name, outcome in r["bad_models"].items():
        # The sidebar wraps a long message to its width, anywhere in a word or a path: compare
        # the labels run together, without the spaces.
        panel = "".join(outcome["panel"]).replace(" ", "")
        assert "Modelnotloaded" in panel, (name, outcome["panel"])
        assert name in panel and reasons[name].replace(" ", "") in panel, (name, outcome["panel"])
        assert outcome["panel_again"], name
        assert outcome["run"]["raised"] and name in outcome["run"]["message"], (
            name,
            outcome["run"],
        )
        assert outcome["unchanged"], (name, outcome["changes"])
    assert r["good_after"] == ["FINISHED"]
    assert not any("Model not loaded" in label for label in r["panel_after"])
