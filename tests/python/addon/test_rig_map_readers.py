"""The two readers of a rig map file (docs/FORMAT.md, "Rig maps") agree: the add-on's
core/mapping.from_dict (bpy-free Python: Blender reads maps onto an armature) and the native
parse_rig_map (`--map FILE.json` in the CLI and the BVH reader). On every document below
both accept with the same joints, chains, chain modes, position bones, root motion and
follows, or both refuse with an error naming the same field. What only one side uses is
left out: `settings`, `in_place` and `scale_root` are Blender's; `axis_conversion` and
`unit_scale` a BVH skeleton's."""

import copy
import json

import pytest

import dancelm_native as dn
from dancelm.core import mapping

SKELETON = ["Hips", "Spine", "Spine1", "Chest", "Neck", "Head", "ThighL", "ThighL_twist"]
BASE = {"format": "dancelm-rig-map", "version": 1, "joints": {"pelvis": "Hips"}}


def doc(**changes):
    d = copy.deepcopy(BASE)
    for key, value in changes.items():
        if value is DROP:
            d.pop(key, None)
        elif key == "joints":
            d["joints"].update(value)
        else:
            d[key] = value
    return d


DROP = object()

ACCEPTED = [
    BASE,
    doc(preset="mixamo", root_motion="Hips", follows={"Spine1": "Spine"}),
    doc(
        joints={
            "spine1": {"bone": "Spine", "chain": ["Spine1"], "chain_mode": "bend"},
            "spine3": {"bone": "Chest", "position": "Neck", "confidence": 0.5, "reason": "x"},
            "left_hip": {"bone": "ThighL", "chain": ["ThighL_twist"]},
            "head": "Head",
        }
    ),
    doc(joints={"neck": "", "head": {"bone": None}, "spine1": {"bone": "Spine", "chain": []}}),
    doc(joints={"spine1": {"bone": "Spine", "chain": [], "chain_mode": "spin"}}),
    doc(root_motion="", follows=None, preset=None),
    doc(joints={"spine1": {"bone": "Spine", "confidence": "high", "reason": 3}}),
]

# (document, the field the error must name)
REFUSED = [
    (doc(format="other"), "format"),
    (doc(version=2), "version"),
    (doc(version=True), "version"),
    (doc(joints=DROP), "joints"),
    (dict(BASE, joints=["Hips"]), "joints"),
    (doc(joints={"tail": "Spine"}), "'tail' is not an SMPL joint"),
    (doc(joints={"spine1": 5}), "joints.spine1"),
    (doc(joints={"spine1": {"bone": 5}}), "joints.spine1.bone"),
    (doc(joints={"spine1": {"bone": 0}}), "joints.spine1.bone"),
    (doc(joints={"spine1": {"bone": "Spine", "chain": "Spine1"}}), "joints.spine1.chain"),
    (doc(joints={"spine1": {"bone": "Spine", "chain": ["Spine1", 7]}}), "joints.spine1.chain[1]"),
    (
        doc(joints={"spine1": {"bone": "Spine", "chain": ["Spine1"], "chain_mode": "spin"}}),
        "joints.spine1.chain_mode",
    ),
    (doc(joints={"spine1": {"bone": "Spine", "position": 5}}), "joints.spine1.position"),
    (doc(joints={"spine1": "Hips"}), "'Hips' is used for both"),
    (doc(joints={"spine1": "Spine", "spine2": {"bone": "Chest", "chain": ["Spine"]}}), "both"),
    (doc(joints={"spine1": "Ribs"}), "joints.spine1.bone is 'Ribs'"),
    (doc(root_motion="Root"), "root_motion is 'Root'"),
    (doc(root_motion=3), "root_motion"),
    (doc(follows={"Spine1": "Pole"}), "follows.Spine1"),
    (doc(follows=["Spine"]), '"follows"'),
    (doc(preset=4), '"preset"'),
    (dict(BASE, joints={"spine1": "Spine"}), "pelvis"),
]


def python_read(d):
    m = mapping.from_dict(copy.deepcopy(d), SKELETON, what="map.json")
    return {
        "bones": m.bones,
        "chains": {j: list(c) for j, c in m.chains.items()},
        "chain_modes": m.chain_modes,
        "positions": m.positions,
        "root_motion": m.root_motion,
        "follows": m.follows,
        "preset": m.preset,
    }


def native_read(d):
    m = dn.parse_rig_map(json.dumps(d), "map.json", SKELETON)
    assert m["method"] == "file"
    keys = ("bones", "chains", "chain_modes", "positions", "root_motion", "follows", "preset")
    return {k: m[k] for k in keys}


@pytest.mark.parametrize("d", ACCEPTED, ids=range(len(ACCEPTED)))
def test_both_readers_accept_with_the_same_map(d):
    assert python_read(d) == native_read(d)


@pytest.mark.parametrize("d,field", REFUSED, ids=[f for _, f in REFUSED])
def test_both_readers_refuse_naming_the_field(d, field):
    with pytest.raises(ValueError) as py_error:
        python_read(d)
    with pytest.raises(ValueError) as native_error:
        native_read(d)
    for e in (py_error, native_error):
        assert "map.json" in str(e.value) and field in str(e.value), str(e.value)


def test_what_the_add_on_writes_the_native_reader_reads(tmp_path):
    m = mapping.from_dict(ACCEPTED[2], SKELETON)
    path = tmp_path / "rig.json"
    mapping.save_json(str(path), m)
    with open(path, encoding="utf-8") as f:
        text = f.read()
    native = dn.parse_rig_map(text, str(path), SKELETON)
    assert native["bones"] == m.bones and native["chains"] == m.chains
    assert native["confidence"]["spine3"] == pytest.approx(0.5)
    assert native["reasons"]["spine3"] == "x"
