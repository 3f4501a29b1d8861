"""dancelm.generate_continuation end to end on non-SMPL rigs (scenarios/generate_rigs.py,
one Blender launch for all of it): a Mixamo A-pose rig under a rotated armature object with
a kept mapping, and a generated Rigify rig keyed on its FK controls and judged on its DEF-
bones; failed runs on the Rigify rig change nothing; the demo model, when it exists."""

import json

import pytest
from conftest import REPO

DEMO = REPO / "addon" / "dancelm" / "models" / "demo.safetensors"
FRAMES = 24
_runs: dict = {}


@pytest.fixture
def run(blender, addon_zip, tiny_model, tmp_path_factory):
    """The scenario's report, once per Blender for the whole module."""
    if blender.name not in _runs:
        folder = tmp_path_factory.mktemp(f"rigs-{blender.name}")
        args = {"zip": str(addon_zip), "model": str(tiny_model), "frames": FRAMES}
        if DEMO.exists():
            args["demo_model"] = str(DEMO)
        _runs[blender.name] = blender.scenario("generate_rigs", args, folder)
    return _runs[blender.name]


def check_good_run(r, source, root_bone, whole_rotation_shown=True):
    names = [f"{source}.dancelm.s4.v1", f"{source}.dancelm.s4.v2"]
    assert r["ret"] == ["FINISHED"], r["error"]
    assert set(names) <= set(r["actions"]) and r["assigned"] == names[0]
    assert r["source_unchanged"]
    for name in names:
        assert r["missing_keys"][name] == [], name
    assert r["metadata"]["generated"] == [25, 24 + FRAMES]
    # Root translation on one bone, the animator-facing one.
    assert r["root_motion_bone"] == root_bone
    assert r["location_keyed_bones"] == [root_bone]
    # Controlled joints come back exactly as keyed: their bones' rotation keys
    # are the source action's values to float precision, and so is what Blender shows,
    # read back through the native Retarget on the bones that render.
    assert r["exact_bones"] and r["exact_keys_max_abs_diff"] < 1e-6, (
        r["exact_bones"],
        r["exact_keys_max_abs_diff"],
    )
    for joint, e in r["controlled"].items():
        assert e["input_outside_model_range"] == [], (joint, e)
        assert e["keys_max_deg"] < 1e-3, (joint, e)
        assert e["shown_direction_max_deg"] < 0.05, (joint, e)
        if whole_rotation_shown:
            assert e["shown_max_deg"] < 0.01, (joint, e)
            assert e["shown_vs_keys_max_deg"] < 0.01, (joint, e)
    assert r["uncontrolled_max_change_deg"] > 1.0, "uncontrolled joints must be generated"
    assert len(r["shown_cosines"]) >= 17
    for joint, c in r["shown_cosines"].items():
        assert c >= 0.995, (joint, c)


def test_mixamo_apose_rotated_object_with_kept_mapping(run):
    r = run["mixamo"]
    check_good_run(r, "Mixamo.prompt", "mixamorig:Hips")
    # The kept mapping (right hand unmapped) is what ran: named in the result, not keyed.
    assert r["metadata"]["rig"] == "Mixamo: 23 of 24 joints [kept on the armature]"
    assert r["unmapped_keyed"] == []
    assert r["shown_trans_max_err_m"] < 1e-4


def test_panel_shows_the_mapping_generation_uses(run):
    p = run["panel"]
    summary = run["mixamo"]["metadata"]["rig"]
    assert summary == "Mixamo: 23 of 24 joints [kept on the armature]"
    # The main panel: a short summary of the kept mapping that ran (not re-detected; wrapped
    # where it does not fit one line), no per-joint map.
    assert "Rig: Mixamo, 23/24 joints (kept)" in " ".join(p["labels"]), p["labels"]
    assert not any("24/24" in label for label in p["labels"])
    assert p["searches"] == []
    # The Rig mapping sub-panel: the whole summary (wrapped over lines as needed) and the
    # joint map, editable (the mapping is kept), each field under a label naming its bone.
    assert summary in " ".join(p["tools_labels"]), p["tools_labels"]
    searches = dict((j, b) for j, b in p["tools_searches"] if j != "root_motion")
    assert (
        len(searches) == 24
        and searches["right_hand"] == ""
        and searches["left_elbow"] == "mixamorig:LeftForeArm"
    )
    assert "L elbow: mixamorig:LeftForeArm" in " ".join(p["tools_labels"])
    assert {
        "dancelm.rig_map_keep",
        "dancelm.rig_map_forget",
        "dancelm.rig_map_save",
        "dancelm.rig_map_load",
    } <= set(p["tools_operators"])


def test_failed_runs_on_a_rigify_rig_change_nothing(run):
    f = run["rigify"]["failures"]
    assert "unknown genre 'polka'" in f["unknown_genre"]["error"]
    assert "failed to load" in f["model_fails_to_load"]["error"]
    assert "simulated failure while writing variation 2" in f["write_fails"]["error"]
    assert f["write_fails"]["write_calls"] == 2  # it failed after the first variation was written
    assert f["cancelled"]["error"] == "cancelled"
    for case, outcome in f.items():
        assert outcome["ret"] == ["CANCELLED"], case
        assert outcome["unchanged"], (
            f"{case}: custom properties, actions or the source action changed"
        )


def test_generated_rigify_rig_keys_fk_controls_and_def_bones_follow(run):
    rig = run["rigify"]
    assert rig["preset"] == "Rigify FK"
    # The limbs were not in FK before; the good run switched them, in its own undo step.
    assert rig["settings_before"]["thigh_parent.L[IK_FK]"] != 1.0
    g = rig["good"]
    assert g["settings_after"]["thigh_parent.L[IK_FK]"] == 1.0
    assert g["settings_after"]["upper_arm_parent.L[IK_FK]"] == 1.0
    # Its DEF- limb bones stretch towards tweak controls (twist renders through B-bones):
    # judged on where they point.
    check_good_run(g, "Rigify.prompt", "torso", whole_rotation_shown=False)
    assert g["judged_on"] == "Rigify DEF"
    # The DEF- pelvis renders on the keyed translation (the body control moves the body).
    assert g["trans_range_m"] > 0.01
    assert g["shown_trans_max_err_m"] < 1e-3
    assert g["after_undo"], "undo must restore the rig settings and the action"


def test_demo_model_on_a_mixamo_rig(run):
    if "demo" not in run:
        pytest.skip(f"no demo model at {DEMO} (scripts/train.py makes it)")
    d = run["demo"]
    assert d["ret"] == ["FINISHED"], d["error"]
    assert d["source_unchanged"] and all(v == [] for v in d["missing_keys"].values())
    # The demo model's channels span the angles of its training data: keys beyond them are
    # clamped for the model (the job warns), but come back exactly as keyed all the same.
    assert d["exact_keys_max_abs_diff"] < 1e-6
    for joint, e in d["controlled"].items():
        assert e["keys_max_deg"] < 1e-3, (joint, e)
        assert e["shown_vs_keys_max_deg"] < 0.01, (joint, e)


def test_report_is_json_serialisable(run):
    json.dumps(run)
