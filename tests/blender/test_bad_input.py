"""Each bad input reports an error naming the problem, and nothing in the file changes."""

EXPECTED = {
    "no_armature": "no armature given",
    "missing_object": "no object named 'Nope'",
    "not_an_armature": "'Cube' is a mesh, not an armature",
    "no_matching_bones": "armature 'Plain' has no bones that a rig preset maps to SMPL",
    # "controlled_bone_missing" (armature NoElbow) is left out since the mapping engine: its
    # elbow renamed `forearm_x` is now recognised as the elbow (forearm is an elbow synonym,
    # the chain places it), so that rig no longer lacks one. A rig truly without an elbow
    # needs a scenario of its own.
    "unknown_controlled_joint": "controlled joint 'left_wing' is not one the model generates",
    "no_action": "armature 'Unkeyed' has no action",
    "empty_range": "the prompt range 20..10 is empty",
    "zero_frames": "frames to generate must be at least 1",
    "nan_keys": "bone 'left_shoulder' rotation_quaternion[1] is not a number at frame",
    "model_fails_to_load": "garbage.safetensors' failed to load",
    "model_missing": "cannot be read",
    "unknown_genre": "unknown genre 'polka'",
    "unknown_dancer": "unknown dancer 'nobody'",
    "bvh_folder_missing": "does not exist",
    "top_p_zero": "generation failed: top_p must be in (0, 1], got 0",
    "negative_temperature": "generation failed: temperature must be a number >= 0, got -0.5",
    "too_many_variations": "generation failed: variations must be between 1 and 64, got 65",
}


def test_bad_inputs_report_and_change_nothing(blender, addon_zip, tiny_model, tmp_path):
    r = blender.scenario("bad_inputs", {"zip": str(addon_zip), "model": str(tiny_model)}, tmp_path)
    for case, expected in EXPECTED.items():
        outcome = r[case]
        assert outcome["raised"], f"{case}: no error reported"
        assert expected in outcome["message"], f"{case}: {outcome['message']}"
        assert outcome["unchanged"], f"{case}: the file changed"
    assert (
        "unknown genre 'polka'" in r["unknown_genre"]["message"]
        and "salsa" in r["unknown_genre"]["message"]
    )
    assert r["good_after"]["ret"] == ["FINISHED"]
    assert r["greedy"]["ret"] == ["FINISHED"]
