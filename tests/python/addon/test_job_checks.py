"""The generate operator's checks that need no Blender (addon/dancelm/core/job_checks.py):
each bad input refused with a message that names it and says what was expected; the
Blender side (job.py) reports the same messages (tests/blender/test_bad_input.py)."""

import pytest

from dancelm.core import job_checks
from dancelm.core.mapping import PRESETS

VOCAB = {
    "dancer": ["none", "aist_d04"],
    "genre": ["none", "krump", "salsa"],
    "music": ["none"],
    "source": ["none", "aist"],
}


def test_the_armature_must_be_named_exist_and_be_an_armature():
    job_checks.check_armature("Rig", "ARMATURE")
    with pytest.raises(ValueError, match=r"^no armature given \(set 'armature'"):
        job_checks.check_armature("", None)
    with pytest.raises(ValueError, match=r"^no object named 'Rig'$"):
        job_checks.check_armature("Rig", None)
    with pytest.raises(ValueError, match=r"^object 'Cube' is a mesh, not an armature$"):
        job_checks.check_armature("Cube", "MESH")


def test_conditions_resolve_aliases_and_refuse_unknown_groups_and_values():
    got = job_checks.resolve_conditions({"genre": "gKR", "dancer": "", "tempo": ""}, VOCAB, "m")
    assert got == {"genre": "krump", "dancer": "none"}  # a group the model lacks, unasked
    with pytest.raises(ValueError, match=r"unknown conditioning group 'tempo' \(the model has "):
        job_checks.resolve_conditions({"tempo": "fast"}, VOCAB, "m")
    with pytest.raises(
        ValueError, match=r"^unknown genre 'tango' for model m.safetensors \(known: none, krump"
    ):
        job_checks.resolve_conditions({"genre": "tango"}, VOCAB, "m.safetensors")


def test_a_rig_without_mapped_bones_is_refused_naming_the_presets():
    job_checks.check_mapped(3, "Rig")
    with pytest.raises(ValueError) as e:
        job_checks.check_mapped(0, "Rig")
    assert "armature 'Rig' has no bones that a rig preset maps to SMPL" in str(e.value)
    assert ", ".join(PRESETS) in str(e.value) and "'pelvis'" in str(e.value)


def test_joints_without_bones_are_a_warning():
    bones = {"pelvis": "hips", "left_knee": "knee.L"}
    assert job_checks.unmapped_joints_warning(["pelvis", "left_knee"], bones, "Rig") is None
    warning = job_checks.unmapped_joints_warning(["pelvis", "neck", "head"], bones, "Rig")
    assert (
        warning == "armature 'Rig' lacks bones for neck, head; they are generated but not written"
    )


def test_controlled_joints_are_the_models_on_the_rig_each_once():
    bones = {"pelvis": "hips", "left_knee": "knee.L"}
    joints = ["pelvis", "left_knee", "neck"]
    got = job_checks.controlled_joints(["left_knee", "root", "left_knee"], joints, bones, "Rig")
    assert got == ["left_knee", "root"]
    with pytest.raises(ValueError, match=r"'left_wrist' is not one the model generates "):
        job_checks.controlled_joints(["left_wrist"], joints, bones, "Rig")
    with pytest.raises(ValueError, match=r"^controlled joint 'neck' has no bone on armature 'Rig'"):
        job_checks.controlled_joints(["neck"], joints, bones, "Rig")


def test_controlled_joints_need_keys_and_short_keys_are_a_warning():
    bones = {"pelvis": "hips", "left_knee": "knee.L", "neck": "neck"}
    keyed = {"knee.L": 40.0, "hips": 10.0}
    warnings = job_checks.controlled_keys_warnings(["root", "left_knee"], bones, keyed, 100, "A")
    assert warnings == [
        "controlled joint 'left_knee': keys end at frame 40, it holds that pose up to frame 100"
    ]
    assert job_checks.controlled_keys_warnings(["left_knee"], bones, keyed, 40, "A") == []
    with pytest.raises(
        ValueError,
        match=r"^controlled joint 'neck': bone 'neck' has no rotation keys in action 'A'",
    ):
        job_checks.controlled_keys_warnings(["neck"], bones, keyed, 100, "A")
