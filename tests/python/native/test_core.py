"""The core bindings: Clip, rotations, tokenizer, text form, errors as ValueError."""

import json
import unicodedata

import numpy as np
import pytest

import dancelm_native as dn


def wavy_clip(frames=60, fps=30.0, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(frames)[:, None] / fps
    phases = rng.uniform(0, 2 * np.pi, size=(1, 72))
    rotations = (0.3 * np.sin(2.0 * t + phases)).reshape(frames, 24, 3)
    trans = np.concatenate([0.5 * t, 0.9 + 0 * t, -0.2 * t], axis=1)
    return dn.Clip(fps, trans, rotations)


def test_clip_holds_what_it_was_given():
    c = wavy_clip()
    assert c.frames == 60 and c.fps == 30.0
    assert c.trans.shape == (60, 3) and c.rotations.shape == (60, 24, 3)
    assert c.slice(10, 20).frames == 10
    assert dn.concatenate([c, c]).frames == 120
    assert c.joint_positions().shape == (60, 24, 3)


@pytest.mark.parametrize(
    "trans,rot,needle",
    [
        (np.zeros((5, 2)), np.zeros((5, 24, 3)), "trans must have shape"),
        (np.zeros((5, 3)), np.zeros((5, 23, 3)), "rotations must have shape"),
        (np.zeros((5, 3)), np.zeros((4, 24, 3)), "5 frames but rotations has 4"),
    ],
)
def test_clip_shape_errors_name_the_field(trans, rot, needle):
    with pytest.raises(ValueError, match=needle):
        dn.Clip(30.0, trans, rot)


def test_nan_is_refused_with_frame_and_joint():
    rot = np.zeros((4, 24, 3))
    rot[3, 18, 1] = np.inf
    with pytest.raises(ValueError, match="frame 3, joint left_elbow"):
        dn.Clip(30.0, np.zeros((4, 3)), rot)


def test_rotation_conversions_agree_with_each_other():
    rng = np.random.default_rng(3)
    for _ in range(50):
        v = rng.normal(size=3)
        v *= min(1.0, 3.0 / np.linalg.norm(v))
        m = dn.axis_angle_to_matrix(v)
        assert np.allclose(m @ m.T, np.eye(3), atol=1e-12)
        assert np.allclose(dn.matrix_to_axis_angle(m), v, atol=1e-9)
        for order in ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"):
            assert np.allclose(
                dn.euler_to_matrix(dn.matrix_to_euler(m, order), order), m, atol=1e-9
            )
    with pytest.raises(ValueError, match="invalid Euler order"):
        dn.euler_to_matrix([0, 0, 0], "XYX")


def test_text_alphabet_is_alphanumeric_and_exact():
    tok = dn.Tokenizer(json.dumps({**json.loads(dn.default_spec_json()), "bins": dn.MAX_BINS}))
    ids = np.arange(dn.MAX_BINS)
    text = tok.to_text(ids)
    assert len(text) == dn.MAX_BINS and len(set(text)) == dn.MAX_BINS
    assert all(ch.isalnum() for ch in text)
    assert unicodedata.normalize("NFC", text) == text
    assert np.array_equal(tok.from_text(text), ids)


def test_encode_decode_and_text_round_trip():
    clip = wavy_clip(90)
    spec = json.loads(dn.fit_spec(dn.default_spec_json(), [clip], 0.0))
    spec["conditions"]["genre"] = ["none", "salsa"]
    tok = dn.Tokenizer(json.dumps(spec))
    ids = tok.encode(clip, {"genre": "salsa"})
    assert ids[0] == tok.bos_id and tok.token_name(int(ids[2])) == "<genre:salsa>"
    assert len(ids) == tok.prefix_length + 90 * tok.tokens_per_frame
    text = tok.to_text(ids)
    assert text.split(" ")[5] == tok.to_text(ids[5 : 5 + tok.channels])  # one word per frame
    assert np.array_equal(tok.from_text(text), ids)
    decoded = tok.decode(ids, dn.root_state_at(clip, 0))
    assert decoded.frames == 90
    report = tok.quantization_report(clip)
    assert report["frames"] == 90
    assert set(report["per_joint"]) == set(tok.joints)
    for joint, e in report["per_joint"].items():
        assert e["max_abs_in_range_error_deg"] <= e["half_bin_deg"] + 1e-9, joint
    assert report["mean_abs_error_deg"] < 0.5


def test_resampling_to_the_tokenizer_fps_happens_on_encode():
    clip = wavy_clip(121, fps=120.0)
    tok = dn.Tokenizer()
    assert tok.encode_frames(clip).shape == (31, tok.channels)


def test_tokenizer_errors_are_value_errors_naming_the_problem():
    tok = dn.Tokenizer()
    with pytest.raises(ValueError, match=r"unknown genre 'tango' \(valid: none\)"):
        tok.encode(wavy_clip(3), {"genre": "tango"})
    with pytest.raises(ValueError, match="never closed"):
        tok.from_text("<bos")
    with pytest.raises(ValueError, match="ends inside a frame"):
        tok.decode([1, 2, 3])
    with pytest.raises(ValueError, match="out of range"):
        tok.to_text([10**6])
    with pytest.raises(ValueError, match="unknown SMPL joint 'elbow'"):
        spec = json.loads(dn.default_spec_json())
        spec["joints"][-1] = "elbow"
        dn.Tokenizer(json.dumps(spec))
    with pytest.raises(ValueError, match="not valid JSON"):
        dn.Tokenizer("{")


def test_folding_keeps_world_orientation_of_kept_joints():
    clip = wavy_clip(10)
    tok = dn.Tokenizer()
    folded = dn.fold_joints(clip, tok.joints)
    names = dn.smpl_joint_names()
    parents = dn.smpl_parents()

    def world(c, t):
        out = []
        for j in range(24):
            local = dn.axis_angle_to_matrix(c.rotations[t, j])
            out.append(local if parents[j] < 0 else out[parents[j]] @ local)
        return out

    for t in range(10):
        a, b = world(clip, t), world(folded, t)
        for joint in tok.joints:
            j = names.index(joint)
            assert np.allclose(a[j], b[j], atol=1e-9), joint


def test_shared_facts_match_the_tokenizer_and_conventions():
    """CONDITION_GROUPS, channel_names and bvh_convention_joints are what Python code reads
    instead of copying the native tables."""
    tok = dn.Tokenizer()
    assert len(dn.CONDITION_GROUPS) == tok.prefix_length - 1
    assert set(dn.CONDITION_GROUPS) == set(tok.conditions)
    assert dn.channel_names(tok.joints) == tok.channel_names
    assert dn.channel_names(["head"], root_channels=False) == ["head.x", "head.y", "head.z"]
    mb = dn.bvh_convention_joints("cgspeed_mb31")
    assert mb["pelvis"] == "Hips" and mb["left_wrist"] == "LeftFingerBase"
    assert set(mb) <= set(dn.smpl_joint_names())
    with pytest.raises(ValueError, match="cgspeed_mb31"):
        dn.bvh_convention_joints("no_such_convention")
