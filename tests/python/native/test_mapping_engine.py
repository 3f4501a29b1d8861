"""The mapping engine from Python and the command line: a BVH of a humanoid no convention
knows (joint names as another dance dataset writes them, in centimetres; names with spaces)
reads through the engine, with units from the skeleton's height; `--map FILE.json` overrides;
a non-humanoid is refused naming what is missing; the add-on's detect maps a rig no preset
knows by its hierarchy, with a confidence and a reason per joint, and keeps them in its JSON."""

import json
import subprocess

import numpy as np
import pytest

import dancelm_native as dn
from dancelm.core import mapping

SMPL = list(dn.smpl_joint_names())
SMPL_PARENTS = list(dn.smpl_parents())

# The joint names of the dataset's BVH files, each with the SMPL joint it is, or None.
DATASET_JOINTS = [
    ("joint_Root", None, None),
    ("Hips", "joint_Root", "pelvis"),
    ("Spine", "Hips", "spine1"),
    ("Chest", "Spine", "spine3"),
    ("Neck", "Chest", "neck"),
    ("Head", "Neck", "head"),
] + [
    (f"{part}_{S}", parent.format(S=S) if "{S}" in parent else parent, f"{side}_{smpl}")
    for S, side in (("L", "left"), ("R", "right"))
    for part, parent, smpl in (
        ("Shoulder", "Chest", "collar"),
        ("UpperArm", "Shoulder_{S}", "shoulder"),
        ("LowerArm", "UpperArm_{S}", "elbow"),
        ("Hand", "LowerArm_{S}", "wrist"),
        ("UpperLeg", "Hips", "hip"),
        ("LowerLeg", "UpperLeg_{S}", "knee"),
        ("Foot", "LowerLeg_{S}", "ankle"),
        ("Toes", "Foot_{S}", "foot"),
    )
]


def smpl_rest():
    """SMPL's rest world positions (metres, Y up, facing +Z)."""
    offsets = np.array(dn.smpl_offsets(), dtype=float)
    pos = np.zeros((24, 3))
    for j, p in enumerate(SMPL_PARENTS):
        pos[j] = offsets[j] + (pos[p] if p >= 0 else 0)
    return pos


def write_bvh(path, joints, unit=100.0, frames=4, seed=0):
    """A BVH of these joints (name, parent, SMPL joint) at SMPL's proportions in `unit` per
    metre, the root on the floor, with random rotations."""
    rest = smpl_rest()
    floor = np.array([0, rest[SMPL.index("left_ankle"), 1] - 0.08, 0])
    world = {}
    for name, _, smpl in joints:
        world[name] = rest[SMPL.index(smpl)] if smpl else floor
    children = {}
    for name, parent, _ in joints:
        children.setdefault(parent, []).append(name)
    lines = ["HIERARCHY"]

    def emit(name, parent, depth):
        pad = "  " * depth
        off = (world[name] - (world[parent] if parent else 0)) * unit
        lines.append(f"{pad}{'ROOT' if parent is None else 'JOINT'} {name}")
        lines.append(pad + "{")
        lines.append(f"{pad}  OFFSET {off[0]:.6f} {off[1]:.6f} {off[2]:.6f}")
        channels = "6 Xposition Yposition Zposition" if parent is None else "3"
        lines.append(f"{pad}  CHANNELS {channels} Zrotation Xrotation Yrotation")
        kids = children.get(name, [])
        if not kids:
            lines.extend([pad + "  End Site", pad + "  {", pad + "    OFFSET 0 5 0", pad + "  }"])
        for kid in kids:
            emit(kid, name, depth + 1)
        lines.append(pad + "}")

    emit(joints[0][0], None, 0)
    rng = np.random.default_rng(seed)
    lines += ["MOTION", f"Frames: {frames}", "Frame Time: 0.033333"]
    for _ in range(frames):
        values = [0.0, floor[1] * unit, 0.0]
        values += list(rng.uniform(-20, 20, size=3 * len(joints)))
        lines.append(" ".join(f"{v:.5f}" for v in values))
    path.write_text("\n".join(lines) + "\n")
    return path


def test_a_dataset_bvh_no_convention_knows_reads_through_the_engine(tmp_path, dancelm_cli):
    path = write_bvh(tmp_path / "dance.bvh", DATASET_JOINTS)
    info = dn.bvh_info(str(path))
    assert info["convention"] == "auto"
    assert info["unit"] == "centimetres" and info["unit_scale"] == 0.01
    expected = {smpl: name for name, _, smpl in DATASET_JOINTS if smpl}
    assert info["joint_map"] == expected
    clip = dn.read_bvh(str(path))
    assert clip.frames == 4
    # The same file in metres reads the same motion (units from the skeleton's height).
    metres = write_bvh(tmp_path / "dance_m.bvh", DATASET_JOINTS, unit=1.0)
    assert dn.bvh_info(str(metres))["unit"] == "metres"
    assert np.allclose(dn.read_bvh(str(metres)).rotations, clip.rotations, atol=1e-4)
    for command in (["convert", str(path), str(tmp_path / "out.bvh")], ["tokenize", str(path)]):
        run = subprocess.run([str(dancelm_cli), *command], capture_output=True, text=True)
        assert run.returncode == 0, run.stderr
    assert (
        "mapped by structure"
        in subprocess.run(
            [str(dancelm_cli), "convert", str(path), str(tmp_path / "o2.bvh")],
            capture_output=True,
            text=True,
        ).stdout
    )


def test_joint_names_with_spaces_read(tmp_path):
    spaced = [
        (n.replace("_L", " L").replace("_R", " R").replace("joint_", "joint "), p, s)
        for n, p, s in DATASET_JOINTS
    ]
    spaced = [
        (n, p.replace("_L", " L").replace("_R", " R").replace("joint_", "joint ") if p else p, s)
        for n, p, s in spaced
    ]
    info = dn.bvh_info(str(write_bvh(tmp_path / "spaced.bvh", spaced)))
    assert info["joint_map"]["left_shoulder"] == "UpperArm L"
    assert "joint Root" in info["joints"]


def test_map_file_overrides_detection(tmp_path, dancelm_cli):
    path = write_bvh(tmp_path / "dance.bvh", DATASET_JOINTS)
    joints = {smpl: {"bone": name} for name, _, smpl in DATASET_JOINTS if smpl}
    # Drop the collars: the map file, not detection, decides.
    del joints["left_collar"], joints["right_collar"]
    map_path = tmp_path / "map.json"
    map_path.write_text(json.dumps({"format": "dancelm-rig-map", "version": 1, "joints": joints}))
    info = dn.bvh_info(str(path), map_file=str(map_path))
    assert info["convention"] == "file" and "left_collar" not in info["joint_map"]
    assert info["unit"] == "centimetres"
    run = subprocess.run(
        [str(dancelm_cli), "tokenize", str(path), "--map", str(map_path)],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr
    joints["left_hip"] = {"bone": "NoSuchJoint"}
    map_path.write_text(json.dumps({"format": "dancelm-rig-map", "version": 1, "joints": joints}))
    with pytest.raises(ValueError, match="NoSuchJoint"):
        dn.read_bvh(str(path), map_file=str(map_path))


def test_a_skeleton_that_is_not_a_humanoid_is_refused_naming_what_is_missing(tmp_path):
    prop = [("Base", None, None), ("Arm1", "Base", "spine1"), ("Arm2", "Arm1", "spine3")]
    path = write_bvh(tmp_path / "crane.bvh", prop)
    with pytest.raises(ValueError, match="no left hand") as e:
        dn.read_bvh(str(path))
    assert "crane.bvh" in str(e.value) and "no head" in str(e.value)


def _rig(names_parents_smpl, axes=None):
    rest = smpl_rest()
    names = [n for n, _, _ in names_parents_smpl]
    parents = [names.index(p) if p else -1 for _, p, _ in names_parents_smpl]
    heads = np.array([rest[SMPL.index(s)] if s else [0, -1.2, 0] for _, _, s in names_parents_smpl])
    if axes is not None:
        heads = heads @ np.asarray(axes).T
    return names, parents, heads


def test_detect_maps_a_rig_no_preset_knows_with_confidence_and_reasons(tmp_path):
    names, parents, heads = _rig(DATASET_JOINTS)
    by_names = mapping.detect(names)  # names only: the presets, as before
    m = mapping.detect(names, parents, heads)
    assert m.method == "structure" and m.name == "mapped by hierarchy"
    assert m.count > by_names.count
    assert m.bones == {smpl: name for name, _, smpl in DATASET_JOINTS if smpl}
    assert all(0 < m.confidence[j] <= 1 for j in m.bones)
    assert "collar" in m.reasons["left_collar"]
    saved = tmp_path / "map.json"
    mapping.save_json(str(saved), m)
    back = mapping.load_json(str(saved), names)
    assert back.bones == m.bones and back.confidence == pytest.approx(m.confidence, abs=1e-3)
    # A preset rig stays its preset, hierarchy or not.
    preset_names = [mapping.PRESETS["Mixamo"].joints[j][0] for j in SMPL]
    rest = smpl_rest()
    preset_parents = [
        preset_names.index(mapping.PRESETS["Mixamo"].joints[SMPL[p]][0]) if p >= 0 else -1
        for p in SMPL_PARENTS
    ]
    got = mapping.detect(preset_names, preset_parents, rest)
    assert got.preset == "Mixamo" and got.method == "preset"
    assert got.bones == mapping.detect(preset_names).bones


def test_engine_profiles_are_the_presets():
    assert list(mapping.PRESETS) == [p["name"] for p in dn.rig_profiles()]
    assert mapping.PRESETS["Rigify FK"].root_motion == "torso"
    assert mapping.PRESETS["Rigify FK"].priority == 1
    assert mapping.PRESETS["Daz Genesis"].chains["left_hip"] == ("lThighTwist",)


def test_generate_and_score_take_the_dataset_bvh_as_prompt_with_a_map(tmp_path, dancelm_cli):
    from model_testing import spec_json, write_spread_model

    model = tmp_path / "tiny.safetensors"
    write_spread_model(model, "tiny", 5, spec_json({"dancer": ["alice"], "genre": ["salsa"]}))
    path = write_bvh(tmp_path / "dance.bvh", DATASET_JOINTS, frames=12)
    joints = {smpl: name for name, _, smpl in DATASET_JOINTS if smpl}
    map_path = tmp_path / "map.json"
    map_path.write_text(json.dumps({"format": "dancelm-rig-map", "version": 1, "joints": joints}))
    out = tmp_path / "out.bvh"
    for args in (
        ["generate", model, "--frames", 3, "--out", out, "--prompt", path, "--quiet"],
        ["generate", model, "--frames", 3, "--out", out, "--prompt", path, "--map", map_path],
        ["score", model, path, "--map", map_path],
        ["score", model, path],
    ):
        run = subprocess.run([str(dancelm_cli), *map(str, args)], capture_output=True, text=True)
        assert run.returncode == 0, (args, run.stderr)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"format": "dancelm-rig-map", "version": 2, "joints": joints}))
    run = subprocess.run(
        [str(dancelm_cli), "score", str(model), str(path), "--map", str(bad)],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 2 and "version 2 is not supported" in run.stderr
