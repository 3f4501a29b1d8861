"""The sidebar as an animator meets it, in both Blenders: one launch of
scenarios/sidebar.py each, read by the tests below."""

import re

import pytest
from conftest import NARROW_ELBOW

_runs: dict = {}


@pytest.fixture
def run(blender, addon_zip, labelled_model, tiny_model, tmp_path_factory):
    if blender.name not in _runs:
        _runs[blender.name] = blender.scenario(
            "sidebar",
            {"zip": str(addon_zip), "model": str(labelled_model), "old_model": str(tiny_model)},
            tmp_path_factory.mktemp(f"sidebar-{blender.name}"),
        )
    return _runs[blender.name]


def test_the_panel_follows_the_active_armature_and_pins(run):
    f = run["follow"]
    assert f["active_smpl"] == "Armature" and f["label_active_smpl"] == "Armature"
    assert f["active_mixamo"] == "Mixamo"
    assert f["active_mesh"] == "Mixamo", "a selected character mesh means its armature"
    assert f["pinned_armature"] == "Mixamo" and f["pinned_then_active_smpl"] == "Mixamo"
    assert f["pinned_shows_field"]
    assert f["unpinned"] == "Armature"
    assert f["picked_pins"] and f["picked"] == "Mixamo"


def test_control_by_body_part_with_the_rigs_bone_names(run):
    p = run["parts"]
    assert p["group_labels"] == [
        "Left arm",
        "Right arm",
        "Left leg",
        "Right leg",
        "Spine and head",
        "Root",
    ]
    assert p["groups"]["Left arm"] == ["left_shoulder", "left_elbow"]
    assert p["groups"]["Spine and head"] == ["spine3", "neck"]
    assert p["groups"]["Root"] == ["root", "pelvis"]
    # The joints are named by the Mixamo rig's own bones; the SMPL name is in the tooltip.
    assert p["checkbox_texts"][:2] == ["LeftArm", "LeftForeArm"]
    assert "Path: Hips" in p["checkbox_texts"] and "Hips" in p["checkbox_texts"]
    for joint, tip in p["tooltips"].items():
        assert f"SMPL {joint}" in tip, (joint, tip)
    # A group's checkbox sets its joints; partly on, it shows how many.
    assert p["after_left_arm"] == ["left_elbow", "left_shoulder"] and p["group_left_arm_on"]
    assert p["partial_group_on"] is False and p["partial_texts"] == ["Left arm (1/2)"]
    assert p["after_none"] == []
    # "Keyed bones": the SMPL rig's arms are keyed after the prompt, nothing else is.
    assert p["keyed_ret"] == ["FINISHED"]
    assert p["keyed"] == ["left_elbow", "left_shoulder"]


def test_conditioning_values_in_words(run):
    w = run["words"]
    assert w["genre"][0][:2] == ["none", "Any"]
    assert ["salsa", "Salsa (CMU subjects 60/61)"] == w["genre"][1][:2]
    assert "Couple dance from the CMU takes" in w["genre"][1][2]
    assert [v[:2] for v in w["genre"][2:]] == [["walk", "Walk"], ["modern", "Modern dance"]]
    assert w["dancer"][1][:2] == ["cmu60", "CMU subject 60"]
    assert w["dancer"][2][:2] == ["cmu61", "cmu61"], "a value without a label shows its raw name"
    assert w["music"] == [["none", "Any", w["music"][0][2]]]
    assert w["shown"] == ["CMU subject 60", "Salsa (CMU subjects 60/61)"]
    # A combination never trained together gets a line in the conditions box, nothing more.
    warning = "dancer cmu60 is trained with genre salsa only, not walk"
    assert not any("trained with genre" in label for label in w["salsa_labels"])
    assert " ".join(w["walk_labels"]).find(warning.split(" only")[0]) >= 0
    # A model file without labels: raw names, none as "Any".
    assert w["old"]["genre"] == [["none", "Any"], ["salsa", "salsa"], ["hiphop", "hiphop"]]
    assert w["old"]["dancer"] == [["none", "Any"], ["d01", "d01"], ["d02", "d02"]]
    # A model that does not load: the message is wrapped over lines, nothing cut.
    assert any(label.startswith("Model not loaded") for label in w["missing_model_labels"])


def test_every_label_fits_the_default_sidebar_width(run):
    # Measured with this Blender's own font (blf) at the default UI scale against the
    # default sidebar width (common.Recorder), over every state the scenario drew.
    assert run["text_count"] > 300 and len(run["states"]) >= 10
    assert {"DanceLM", "Variations", "Rig mapping", "Sampling", "Model"} <= set(run["panels"])
    labels = {t["text"] for t in run["texts"] if not t["field"]}
    cut = [
        t
        for t in run["cut"]
        # an editable field may scroll its value if a label shows all of it
        if not (t["field"] and any(t["text"] in label for label in labels))
    ]
    assert cut == [], "\n".join(
        f"{t['state']} / {t['panel']}: {t['where']} needs {t['need']} px, gets {t['width']}"
        for t in cut
    )


def test_a_click_shows_the_continuation_on_the_timeline_in_one_undo_step(run):
    c = run["click"]
    assert c["before"] == [1, 24, 1]
    assert c["ret"] == ["FINISHED"]
    assert c["after"] == [1, 24 + 36, 25], (
        "end frame at the continuation's end, current frame on its first"
    )
    assert not c["preview"]
    assert c["listed"] == [f"ArmatureAction.dancelm.s7.v{k}" for k in (1, 2, 3)]
    assert c["assigned"] == "ArmatureAction.dancelm.s7.v1"
    # One undo: range, frame, actions and the list as before.
    assert c["after_undo"] == [1, 24, 1]
    assert c["after_undo_actions"] == ["ArmatureAction"] and c["after_undo_listed"] == 0
    # A script's call of dancelm.generate_continuation leaves the range alone.
    assert c["exec"] == {"ret": ["FINISHED"], "range": [1, 24, 1]}
    p = run["preview"]
    assert p["ret"] == ["FINISHED"] and p["use"] and p["scene_end_unchanged"]
    assert p["end"] == 24 + 36 + 12 and p["start"] == 1 and p["current"] == 24 + 36 + 1


def test_variations_side_by_side_keep_and_delete_the_others(run):
    v = run["variations"]
    assert v["ret"] == ["FINISHED"]
    assert v["listed"] == [
        [f"v{k} \u00b7 seed 7", f"ArmatureAction.dancelm.s7.v{k}"] for k in (1, 2, 3)
    ]
    assert (
        v["use_ret"] == ["FINISHED"] and v["assigned_after_use"] == "ArmatureAction.dancelm.s7.v2"
    )
    assert v["rows"] == [
        ["dancelm.use_variation", 0],
        ["dancelm.use_variation", 1],
        ["dancelm.use_variation", 2],
        ["dancelm.delete_other_variations", None],
    ]
    assert v["panel_texts"].count("Keep") == 3 and "Delete the others" in v["panel_texts"]
    # v3 kept, v2 on the armature: v1 goes; the animator's action stays.
    assert v["delete_ret"] == ["FINISHED"]
    assert v["left"] == [
        "ArmatureAction",
        "ArmatureAction.dancelm.s7.v2",
        "ArmatureAction.dancelm.s7.v3",
    ]
    assert v["listed_after_delete"] == [
        "ArmatureAction.dancelm.s7.v2",
        "ArmatureAction.dancelm.s7.v3",
    ]
    assert v["assigned_after_delete"] == "ArmatureAction.dancelm.s7.v2"


def test_progress_in_the_panel_and_the_status_bar_and_cancel(run, blender):
    p = run["progress"]
    assert p["held"] and p["status_bar_hooked"]
    total = 90
    assert re.fullmatch(r"3/90 frames, \d+ s left", p["summary"]), p["summary"]
    assert p["fraction"] == pytest.approx(3 / (total + 1))  # 91 model frames for 90 scene frames
    if blender.name == "blender-3.4":  # no UILayout.progress: a percentage bar and a label
        assert "dancelm_progress" in p["panel_props"] and p["summary"] in p["panel_labels"]
        assert (
            "dancelm_progress" in p["status_bar"]["props"]
            and p["summary"] in p["status_bar"]["labels"]
        )
        assert p["bar_percent"] == pytest.approx(100 * 3 / (total + 1), abs=1e-3)
    else:
        assert p["panel_progress"] == [
            {"factor": pytest.approx(3 / (total + 1)), "text": p["summary"]}
        ]
        assert p["status_bar"]["progress"] == p["panel_progress"]
    assert "dancelm.cancel_generation" in p["panel_buttons"] and p["generate_button_hidden"]
    assert "dancelm.cancel_generation" in p["status_bar"]["buttons"]
    assert p["cancel_ret"] == ["FINISHED"] and p["outcome"] == "cancelled"
    assert p["cancel_poll_after"] is False and p["unchanged"]
    assert p["time_texts"] == ["starting", "1 s left", "12 s left", "1:15 left"]


def test_keys_outside_the_models_range_are_named_and_kept_exactly(run):
    c = run["clamp"]
    # The left elbow is keyed at 0.1 rad, then (from frame 40, constant) at 1.0 rad: beyond
    # the model's +-NARROW_ELBOW on the model frames from 40 on.
    assert 0.1 < NARROW_ELBOW < 1.0 / 3**0.5
    share = c["expected_frames"] / c["model_frames"]
    warning = [w for w in c["warnings"] if "leave the range" in w]
    assert len(warning) == 1 and "'left_elbow'" in warning[0], c["warnings"]
    assert (
        f"on {100 * share:.0f}% of the generated frames ({c['expected_frames']})" in warning[0]
    ), warning
    # No clamping of the keys: 1 rad comes back as 1 rad, to the bit.
    assert c["keys_max_abs_diff"] == 0.0 and c["keyed_on_every_frame"]
    assert c["max_angle_deg"] == pytest.approx(57.2958, abs=1e-3)


def _squeezed(text: str) -> str:
    """A row's text without spaces: its wrapped lines may break inside a bone's name."""
    return text.replace(" ", "")


def _shown_percent(text: str):
    """The confidence percentage at the end of a joint's row, or None."""
    found = re.search(r"\((\d+)%\)$", text)
    return int(found.group(1)) if found else None


def _assert_rows_show(rows: dict, bones: dict, confidence: dict, label: str):
    """Each joint's row: its bone, then the engine's confidence as a percentage when it is
    below certainty, the ERROR icon below 75%."""
    assert sorted(rows) == sorted(bones), label
    for joint, bone in bones.items():
        row, sure = rows[joint], confidence[joint]
        shown = _squeezed(row["text"]).split(":", 1)[1]
        percent = _shown_percent(row["text"])
        if sure < 0.999:
            assert percent is not None and abs(percent - 100 * sure) <= 0.5 + 1e-9, (label, row)
            assert shown == _squeezed(f"{bone} ({percent}%)"), (label, row)
        else:
            assert percent is None and shown == _squeezed(bone), (label, row)
        assert row["icon"] == ("ERROR" if sure < 0.75 else "NONE"), (label, joint, sure, row)


def test_the_joint_map_shows_the_engines_confidence_and_keeps_a_picked_bone(run):
    c = run["confidence"]
    engine = c["engine"]
    # The rig no preset names is mapped by its structure, every joint to its own bone, some
    # joints below the ERROR line and some between it and certainty.
    assert engine["method"] == "structure" and engine["bones"] == c["rig_bones"]
    sure = engine["confidence"]
    assert sorted(sure) == sorted(engine["bones"])
    assert any(v < 0.75 for v in sure.values()) and any(0.75 <= v < 0.999 for v in sure.values())
    # Auto-detected: bone, percentage and icon per row; "why:" only with "Show why".
    _assert_rows_show(c["auto"], engine["bones"], sure, "auto-detected")
    assert all(row["why"] == "" for row in c["auto"].values())
    _assert_rows_show(c["auto_why"], engine["bones"], sure, "auto-detected, why")
    for joint, row in c["auto_why"].items():
        assert _squeezed(row["why"]) == _squeezed(f"why: {engine['reasons'][joint]}"), row
    # A preset's map is certain: no percentage, no ERROR icon.
    mixamo = c["preset_rows"]
    assert len(mixamo) == 24
    assert all(_shown_percent(r["text"]) is None and r["icon"] == "NONE" for r in mixamo.values())
    # Kept on the armature: the same confidences and reasons, shown the same.
    assert c["keep"] == [{"armature": "Avatar"}, ["FINISHED"]]
    for joint, (bone, kept_sure, reason) in c["kept_entries"].items():
        assert bone == engine["bones"][joint] and reason == engine["reasons"][joint]
        assert kept_sure == pytest.approx(sure[joint], abs=1e-6)
    _assert_rows_show(c["kept"], engine["bones"], sure, "kept")
    for joint, row in c["kept"].items():
        assert _squeezed(row["why"]) == _squeezed(f"why: {engine['reasons'][joint]}"), row
    # The animator picks the left hand's bone: certain, said so; the right toes unmapped show
    # no percentage. Saved and reopened, the file keeps both, and the mapping generation uses.
    picked = dict(sure, left_hand=1.0, right_foot=1.0)
    bones = dict(engine["bones"], right_foot="(not mapped)")
    assert c["picked_entries"]["left_hand"] == [
        c["rig_bones"]["left_hand"],
        1.0,
        "picked by the animator",
    ]
    assert c["picked_entries"]["right_foot"][0] == ""
    for state in ("picked", "reloaded"):
        _assert_rows_show(c[state], bones, picked, state)
        assert _squeezed(c[state]["left_hand"]["why"]) == "why:pickedbytheanimator"
    assert c["reloaded_entries"] == c["picked_entries"]
    m = c["reloaded_mapping"]
    assert m["source"] == "stored" and "right_foot" not in m["bones"]
    assert m["bones"] == {j: b for j, b in engine["bones"].items() if j != "right_foot"}
    assert m["confidence"]["left_hand"] == 1.0
    assert m["reasons"]["left_hand"] == "picked by the animator"
    assert m["confidence"]["right_knee"] == pytest.approx(sure["right_knee"], abs=1e-3)
