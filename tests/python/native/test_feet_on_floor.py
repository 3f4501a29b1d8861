"""Feet on the floor outside Blender: the setting in the native table, Model.generate's
feet_on_floor / floor / return_contact, the CLI's --feet-on-floor / --no-feet-on-floor, the
shot-list column, and what the add-on says of a rig's IK legs."""

import subprocess

import numpy as np
import pytest

import dancelm_native as dn
from dancelm_tools.random_model import NEW_FORMAT, make_model


@pytest.fixture(scope="module")
def contact_model(tmp_path_factory):
    path = tmp_path_factory.mktemp("feet") / "contact.safetensors"
    make_model("frame-tiny", 2, str(path), **NEW_FORMAT)
    return path


def test_the_setting_is_in_the_native_table():
    s = {s["name"]: s for s in dn.SAMPLING_SETTINGS}["feet_on_floor"]
    assert (s["type"], s["default"], s["cli"], s["min"], s["max"]) == (
        "bool",
        True,
        "feet-on-floor",
        None,
        None,
    )


def test_generate_plants_the_anchor_and_reports_the_second_foot(contact_model):
    model = dn.Model.load(str(contact_model))
    clips, reports = model.generate(90, seed=4, variations=2, return_contact=True)
    held = 0
    for clip, r in zip(clips, reports):
        assert r["frames"] == 90 and r["anchor"].shape == (90,)
        assert r["planted"].shape == r["error"].shape == (90, 2)
        ankles = clip.joint_positions()[:, [7, 8]]  # SMPL left_ankle, right_ankle
        for t in range(1, 90):
            a = r["anchor"][t]
            if a >= 0 and r["anchor"][t - 1] == a:  # sideways it does not move
                d = ankles[t, a] - ankles[t - 1, a]
                assert np.hypot(d[0], d[2]) < 1e-6
                held += 1
        second = r["planted"] & (np.arange(2)[None] != r["anchor"][:, None])
        assert r["held_foot_frames"] == int(second.sum())
        assert r["max_error"] == pytest.approx(float(r["error"][second].max(initial=0.0)))
    assert held > 10
    _, off = model.generate(90, seed=4, feet_on_floor=False, return_contact=True)
    assert off == []  # nothing ran, nothing to report
    _, tokens_on = model.generate(20, seed=4, return_tokens=True)
    _, tokens_off = model.generate(20, seed=4, return_tokens=True, feet_on_floor=False)
    assert not all(np.array_equal(a, b) for a, b in zip(tokens_on, tokens_off))


def test_a_flat_gpt_refuses_it_by_name(tmp_path):
    path = tmp_path / "gpt.safetensors"
    make_model("tiny", 1, str(path))
    model = dn.Model.load(str(path))
    with pytest.raises(Exception, match="feet_on_floor"):
        model.generate(3, feet_on_floor=True)
    assert len(model.generate(3, feet_on_floor=False)) == 1


def test_the_cli_flags(contact_model, dancelm_cli, tmp_path):
    def run(*flags):
        return subprocess.run(
            [str(dancelm_cli), "generate", str(contact_model), "--frames", "30"]
            + ["--out", str(tmp_path / "out.bvh"), *flags],
            capture_output=True,
            text=True,
        )

    on = run()
    assert on.returncode == 0, on.stderr
    assert "feet on the floor:" in on.stderr and "held by IK" in on.stderr
    off = run("--no-feet-on-floor")
    assert off.returncode == 0 and "feet on the floor:" not in off.stderr
    both = run("--feet-on-floor", "--no-feet-on-floor")
    assert both.returncode != 0 and "contradict" in both.stderr


def test_the_shot_list_column(tmp_path, contact_model):
    from dancelm_tools.farm.shot_list import ShotListError, load_shot_list
    from dancelm_tools.farm.shot_run import generate_flags

    (tmp_path / "scene.blend").write_bytes(b"BLENDER-v304")
    text = (
        "shot,blend,armature,frames,feet_on_floor\n"
        "a,scene.blend,A,10,no\n"
        "b,scene.blend,A,10,true\n"
        "c,scene.blend,A,10,\n"
    )
    (tmp_path / "s.csv").write_text(text)
    a, b, c = load_shot_list(str(tmp_path / "s.csv"))
    assert (a.feet_on_floor, b.feet_on_floor, c.feet_on_floor) == (False, True, None)
    assert "--no-feet-on-floor" in generate_flags(a, 1, "r.json")
    assert "--feet-on-floor" in generate_flags(b, 1, "r.json")
    assert not any("feet" in f for f in generate_flags(c, 1, "r.json"))
    bad = "shot,blend,armature,frames,feet_on_floor\nd,scene.blend,A,10,2\n"
    (tmp_path / "bad.csv").write_text(bad)
    with pytest.raises(ShotListError, match="field 'feet_on_floor': expected true or false"):
        load_shot_list(str(tmp_path / "bad.csv"))


def test_a_rigify_rig_says_its_legs_go_to_fk():
    from mapping_golden_rigs import RIGIFY_GENERATED

    from dancelm.core import contact, mapping

    note = contact.leg_ik_note(mapping.detect(list(RIGIFY_GENERATED)).settings)
    assert "switched to FK" in note and "thigh_parent.L" in note and "thigh_parent.R" in note
    smpl = mapping.detect(list(dn.smpl_joint_names())).settings
    assert contact.leg_ik_note(smpl) == ""
