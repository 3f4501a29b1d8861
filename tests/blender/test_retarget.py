"""Retargeting onto every rig kind (retarget_rigs.py builds them from scratch in headless
Blender; retarget_check.py writes one SMPL-space dance through the add-on and measures what
Blender evaluates). Run in both Blenders; the add-on is imported from the checkout."""

import pytest
from conftest import REPO

ALL_JOINTS = 24


_rigs: dict = {}


@pytest.fixture
def rigs(blender, native_library, tmp_path_factory):
    """The rig check's report, once per Blender for the whole module."""
    if blender.name not in _rigs:
        _rigs[blender.name] = blender.scenario(
            "retarget_check",
            {"rigs": None},
            tmp_path_factory.mktemp(f"retarget-{blender.name}"),
        )
    return _rigs[blender.name]


EXPECTED_PRESET = {
    "smpl_tpose": "SMPL",
    "mixamo_apose_fbx": "Mixamo",
    "mixamo_plain_rotated": "Mixamo",
    "daz_apose": "Daz Genesis",
    "cmu_mb": "CMU MotionBuilder",
    "mixamo_missing": "Mixamo",
    "metarig": "Rigify metarig",
    "rigify_generated": "Rigify FK",
    "rigify_def": "Rigify DEF",
    # No preset names these: the mapping engine maps them by hierarchy and rest pose.
    "unreal_fbx": "",
    "vroid_apose": "",
    "vroid_no_collars": "",
    "auto_rig_pro": "",
}


def test_every_rig_kind_follows_the_smpl_motion(rigs):
    found = rigs["rigs"]
    assert set(found) == set(EXPECTED_PRESET)
    for label, r in found.items():
        assert r["preset"] == EXPECTED_PRESET[label], (label, r["summary"], r["notes"])
        # Every judged bone points where the SMPL motion's bone does (mean cosine >= 0.995,
        # here all within float precision), and the keys read back into the same Clip.
        assert len(r["cosine"]) == r["count"], label
        for joint, c in r["cosine"].items():
            assert c["mean"] >= 0.995, (label, joint, c)
        assert r["readback_max_deg"] < 0.1, label
        assert r["readback_trans_max_m"] < 1e-3, label
    # The measure can fail: the same rig measured against another dance does.
    assert found["mixamo_apose_fbx"]["control_other_dance_worst_mean"] < 0.9


def test_rigs_no_preset_knows_are_mapped_by_structure_joint_for_joint(rigs):
    # The rigs' name tables, read from the builder's source (it imports bpy; this runs
    # outside Blender): the map must be exactly the names the rig was built with.
    source = (REPO / "scripts" / "blender" / "retarget_rigs.py").read_text()
    tables = {}
    exec(source[source.index("def sided(") : source.index("MIXAMO = ")], tables)
    for name in ("UNREAL", "VROID", "AUTO_RIG_PRO"):
        start = source.index(f"{name} = sided(")
        exec(source[start : source.index("\n)\n", start) + 3], tables)
    found = rigs["rigs"]
    expected = {
        "unreal_fbx": tables["UNREAL"],
        "vroid_apose": tables["VROID"],
        "vroid_no_collars": {
            j: b for j, b in tables["VROID"].items() if j not in ("left_collar", "right_collar")
        },
        "auto_rig_pro": tables["AUTO_RIG_PRO"],
    }
    for label, names in expected.items():
        r = found[label]
        assert r["method"] == "structure", (label, r["notes"])
        assert r["map"] == names, label
        assert all(0 < r["confidence"][j] <= 1 for j in names), label


def test_detection_reports_counts_alternatives_and_missing_joints(rigs):
    found = rigs["rigs"]
    for label in ("smpl_tpose", "mixamo_apose_fbx", "daz_apose", "cmu_mb", "metarig", "rigify_def"):
        assert found[label]["count"] == ALL_JOINTS and not found[label]["missing"], label
    # Mixamo and CMU MotionBuilder names overlap: the other candidate is shown, not hidden.
    assert ("CMU MotionBuilder", 18) in [
        tuple(a) for a in found["mixamo_apose_fbx"]["alternatives"]
    ]
    assert (
        "Mixamo: 24 of 24 joints (also close: CMU MotionBuilder 18)"
        == found["mixamo_apose_fbx"]["summary"]
    )
    # A rig with missing bones says exactly which ones and still animates the rest.
    missing = found["mixamo_missing"]
    assert sorted(missing["missing"]) == ["left_collar", "left_foot", "right_hand", "spine2"]
    assert missing["count"] == 20 and len(missing["cosine"]) == 20
    assert any(
        "not on this rig: spine2, left_foot, left_collar, right_hand" in n for n in missing["notes"]
    )
    assert missing["folded"] == ["spine1"]  # spine2's bend goes into the bone above
    # A generated Rigify rig: the FK controls win over its (complete) DEF- skeleton, the
    # limbs are switched to FK, and it is judged on the DEF- bones.
    gen = found["rigify_generated"]
    assert gen["judged_on"] == "Rigify DEF"
    assert all(b.startswith("DEF-") for b in gen["judged_bones"].values())
    assert ["Rigify DEF", 24] in gen["alternatives"]
    assert any(n.startswith("picked Rigify FK") for n in gen["notes"])
    assert "thigh_parent.L[IK_FK] = 1.0" in gen["settings_changed"]
    assert gen["missing"] == ["left_hand", "right_hand"]
    # Root motion goes on the torso control (Rigify's body control; `root` is the master that
    # also carries the IK targets), not on the hidden MCH-torso.parent at the top of the
    # hierarchy, and the DEF- pelvis (what renders) lands on the Clip's translation.
    assert gen["root_motion_bone"] == "torso"
    assert gen["location_keyed_bones"] == ["torso"]
    assert gen["trans_range_m"] > 0.5
    assert gen["def_pelvis_trans_max_err_m"] < 1e-4
    # Chains were found where the rig has them.
    assert found["daz_apose"]["chains"]["left_shoulder"] == ["lShldrTwist"]
    assert found["rigify_def"]["chains"]["neck"] == ["DEF-spine.005"]


def test_root_scale_and_in_place(rigs):
    found = rigs["rigs"]
    assert found["smpl_tpose"]["root_scale"] == pytest.approx(1.0, abs=1e-6)
    assert found["mixamo_apose_fbx"]["root_scale"] == pytest.approx(
        1.15, abs=0.01
    )  # legs 15% longer
    assert found["cmu_mb"]["root_scale"] == pytest.approx(0.9, abs=0.01)
    fbx = found["mixamo_apose_fbx"]
    assert fbx["in_place_horizontal_range_m"] < 1e-4  # the dance travels 1 m; in place it does not
    assert fbx["in_place_vertical_range_m"] > 0.05  # but it still bobs


def test_mapping_is_kept_saved_loaded_and_survives_reload(blender, native_library, tmp_path):
    r = blender.scenario("retarget_store", {"folder": str(tmp_path)}, tmp_path)
    assert r["detected"].startswith("Mixamo: 24 of 24")
    assert r["kept_source"] == "stored" and r["edited_bone"] == "mixamorig:Spine2"
    assert r["after_reload"] == r["before_reload"]
    assert r["after_reload"]["in_place"] is True
    assert r["json_loaded_onto_other"] == r["before_reload"]["joints"]
    assert "not_a_bone" in r["bad_bone_error"] and "joints.neck.bone" in r["bad_bone_error"]
    assert "not a DanceLM rig map" in r["bad_format_error"]
    assert r["root_motion_round_trip"] == "mixamorig:Hips"
    assert "root_motion is 'no_such_control'" in r["bad_root_motion_error"]
    assert "Rig: Mixamo, 23/24 joints (kept)" in " ".join(r["panel_labels"]), r["panel_labels"]
    assert "Mixamo: 23 of 24 joints [kept on the armature]" in " ".join(r["mapping_labels"]), r[
        "mapping_labels"
    ]
    searches = dict(r["mapping_searches"])
    assert searches["neck"] == "" and searches["spine3"] == "mixamorig:Spine2"
