"""The add-on's bpy-free logic behind the sidebar and the exact controlled joints, in plain
Python: controls (what comes back as keyed, which keys the model sees clamped), body parts,
conditioning values in words, text wrapping. dancelm.core imports without bpy."""

import json
import math

import numpy as np
import pytest

import dancelm_native
from dancelm.core import body_parts, condition_words, controls, mapping, text_wrap

# SMPL's joints and parents (docs/FORMAT.md section 1), and the default kept joints, as the
# native module has them.
NAMES = list(mapping.SMPL_JOINTS)
PARENTS = list(dancelm_native.smpl_parents())
KEPT = set(json.loads(dancelm_native.default_spec_json())["joints"])


def random_rotvecs(rng, shape):
    axis = rng.normal(size=shape + (3,))
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    return axis * rng.uniform(0.05, 3.0, size=shape + (1,))


def test_folded_joints_follow_the_tokenizer():
    assert controls.folded_ancestors("left_shoulder", KEPT, NAMES, PARENTS) == ["left_collar"]
    assert controls.folded_ancestors("spine3", KEPT, NAMES, PARENTS) == ["spine2", "spine1"]
    assert controls.folded_ancestors("left_elbow", KEPT, NAMES, PARENTS) == []
    assert controls.joints_kept_as_keyed(
        ["root", "left_shoulder", "spine3"], KEPT, NAMES, PARENTS
    ) == ["left_shoulder", "left_collar", "spine3", "spine2", "spine1"]


def test_rotation_vectors_round_trip_near_pi_too():
    rng = np.random.default_rng(1)
    v = random_rotvecs(rng, (200,))
    v[0] = [0.0, math.pi - 1e-7, 0.0]
    m = controls.rotvec_to_matrix(v)
    assert np.allclose(controls.rotvec_to_matrix(controls.matrix_to_rotvec(m)), m, atol=1e-9)


def test_keep_as_keyed_takes_controlled_joints_and_the_keyed_path():
    rng = np.random.default_rng(2)
    T = 7
    generated, keyed = random_rotvecs(rng, (T, 24)), random_rotvecs(rng, (T, 24))
    gen_trans, key_trans = rng.normal(size=(T, 3)), rng.normal(size=(T, 3))
    rot, trans = controls.keep_as_keyed(
        generated, gen_trans, keyed, key_trans, ["left_shoulder", "root"], KEPT, NAMES, PARENTS
    )
    for joint in ("left_shoulder", "left_collar"):
        assert np.array_equal(rot[:, NAMES.index(joint)], keyed[:, NAMES.index(joint)])
    for joint in ("left_elbow", "spine3", "right_collar"):
        assert np.array_equal(rot[:, NAMES.index(joint)], generated[:, NAMES.index(joint)])
    assert np.array_equal(trans, key_trans)
    # root without the pelvis: the keyed heading over the generated tilt.
    p = NAMES.index("pelvis")
    got = controls.rotvec_to_matrix(rot[:, p])
    assert np.allclose(
        controls.heading(got), controls.heading(controls.rotvec_to_matrix(keyed[:, p]))
    )
    tilt = lambda m: controls.rotation_y(-controls.heading(m)) @ m  # noqa: E731
    assert np.allclose(tilt(got), tilt(controls.rotvec_to_matrix(generated[:, p])), atol=1e-9)
    # with the pelvis controlled too, the whole keyed pelvis
    rot, _ = controls.keep_as_keyed(
        generated, gen_trans, keyed, key_trans, ["root", "pelvis"], KEPT, NAMES, PARENTS
    )
    assert np.array_equal(rot[:, p], keyed[:, p])
    # nothing controlled: nothing changes
    rot, trans = controls.keep_as_keyed(
        generated, gen_trans, keyed, key_trans, [], KEPT, NAMES, PARENTS
    )
    assert np.array_equal(rot, generated) and np.array_equal(trans, gen_trans)


def test_clamped_fractions_name_the_joint_and_the_share_of_frames():
    channels = [
        {"name": "root.height", "lo": 0.5, "hi": 1.5},
        {"name": "left_elbow.x", "lo": -0.3, "hi": 0.3},
        {"name": "left_elbow.y", "lo": -0.3, "hi": 0.3},
        {"name": "right_elbow.x", "lo": -1.0, "hi": 1.0},
    ]
    values = np.zeros((10, 4))
    values[:, 0] = 1.0
    values[6:, 2] = 0.8  # 4 of 10 frames beyond hi
    values[0, 1] = -0.5  # one more, below lo
    values[:, 3] = 0.9  # inside
    found = controls.clamped_fractions(values, channels, ["left_elbow", "right_elbow", "root"])
    assert set(found) == {"left_elbow"}
    f = found["left_elbow"]
    assert (
        f["fraction"] == pytest.approx(0.5) and f["frames"] == 5 and f["channel"] == "left_elbow.y"
    )
    assert (f["min"], f["max"], f["lo"], f["hi"]) == (0.0, 0.8, -0.3, 0.3)
    text = controls.clamp_warning("left_elbow", f, "demo.safetensors")
    assert (
        "'left_elbow'" in text
        and "50% of the generated frames (5)" in text
        and "demo.safetensors" in text
    )
    values[:, 0] = 2.0
    assert controls.clamped_fractions(values, channels, ["root"])["root"]["fraction"] == 1.0


class Mapping:
    def __init__(self, bones, chains=None, root_motion=""):
        self.bones, self.chains, self.root_motion = bones, chains or {}, root_motion


def test_body_parts_groups_names_and_keyed_joints():
    controllable = ["root"] + sorted(KEPT)
    by_id = body_parts.BY_ID
    assert body_parts.members(by_id["left_arm"], controllable) == ["left_shoulder", "left_elbow"]
    assert body_parts.members(by_id["root"], controllable) == ["root", "pelvis"]
    every = set().union(*(set(g.joints) for g in body_parts.GROUPS))
    assert every == set(NAMES) | {"root"}, "every joint is in some group"
    m = Mapping(
        {
            "pelvis": "mixamorig:Hips",
            "left_elbow": "mixamorig:LeftForeArm",
            "left_shoulder": "mixamorig:LeftArm",
        },
        chains={"left_shoulder": ["LeftArmTwist"]},
    )
    assert body_parts.display_name("left_elbow", m) == "LeftForeArm"
    assert body_parts.display_name("root", m) == "Path: Hips"
    assert body_parts.display_name("neck", m) == "neck"
    assert (
        body_parts.display_name("root", Mapping({"pelvis": "hips"}, root_motion="torso"))
        == "Path: torso"
    )
    rotation_keys = {"mixamorig:LeftForeArm": 72.0, "mixamorig:Hips": 24.0, "LeftArmTwist": 30.0}
    keyed = body_parts.keyed_joints(
        controllable, m, rotation_keys, {"mixamorig:Hips": 24.0}, 24, root_bones=["mixamorig:Hips"]
    )
    assert keyed == ["left_elbow", "left_shoulder"]  # the shoulder through its chain bone
    keyed = body_parts.keyed_joints(
        ["root"], m, {}, {"mixamorig:Hips": 30.0}, 24, root_bones=["mixamorig:Hips"]
    )
    assert keyed == ["root"]


def test_conditioning_values_in_words_with_fallbacks():
    labels = {
        "genre": {"salsa": {"label": "Salsa (CMU subjects 60/61)", "description": "Couple dance"}},
        "dancer": {"none": {"label": "Anyone at all"}},
    }
    items = condition_words.items("genre", ["none", "salsa", "walk"], labels)
    assert [i[:2] for i in items] == [
        ("none", "Any"),
        ("salsa", "Salsa (CMU subjects 60/61)"),
        ("walk", "walk"),
    ]
    assert "Couple dance" in items[1][2] and "salsa" in items[1][2]
    assert condition_words.label("dancer", "none", labels) == "Anyone at all"
    assert [i[1] for i in condition_words.items("music", ["none", "fast"], {})] == ["Any", "fast"]


def test_wrap_keeps_lines_within_the_width():
    measure = lambda t: 6.0 * len(t)  # noqa: E731
    text = (
        "other presets also match: Rigify DEF (24 joints), CMU MotionBuilder (18 joints); pick one"
    )
    lines = text_wrap.wrap(text, 100.0, measure)
    assert all(measure(line) <= 100.0 for line in lines) and " ".join(lines) == text
    path = "'/tmp/a_very_long_folder_name/missing-model.safetensors' cannot be read"
    lines = text_wrap.wrap(path, 100.0, measure)
    assert all(measure(line) <= 100.0 for line in lines)
    assert "".join(lines).replace(" ", "") == path.replace(" ", "")
    assert lines[0][-1] in "/_-.:", "a long word breaks after a separator that fits"
    # A no-break space joins one word.
    assert text_wrap.wrap("30\u00a0fps", 24.0, measure) == ["30\u00a0f", "ps"]
    assert text_wrap.wrap("", 100.0, measure) == [""]
