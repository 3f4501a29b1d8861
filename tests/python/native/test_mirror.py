"""dancelm_native.mirror_clip through the tokenizer: the mirrored dance's channels are the
original's with left and right swapped and the sideways components negated."""

import numpy as np
import pytest
from motion_fixtures import idle_ended_take

import dancelm_native as dn


def channel_table(tok, clip):
    values = tok.channel_values(clip)
    return {name: values[:, i] for i, name in enumerate(tok.channel_names)}


def partner(name):
    for a, b in (("left_", "right_"), ("right_", "left_")):
        if name.startswith(a):
            return b + name[len(a) :]
    return name


def check_mirrored_channels(clip):
    tok = dn.Tokenizer()
    mirrored = dn.mirror_clip(clip)
    again = dn.mirror_clip(mirrored)
    np.testing.assert_array_equal(again.rotations, clip.rotations)
    np.testing.assert_array_equal(again.trans, clip.trans)
    a, b = channel_table(tok, clip), channel_table(tok, mirrored)
    # Root: turning left becomes turning right, stepping left becomes stepping right.
    np.testing.assert_allclose(b["root.heading_delta"], -a["root.heading_delta"], atol=1e-9)
    np.testing.assert_allclose(b["root.sideways"], -a["root.sideways"], atol=1e-9)
    np.testing.assert_allclose(b["root.forward"], a["root.forward"], atol=1e-9)
    np.testing.assert_allclose(b["root.height"], a["root.height"], atol=1e-12)
    # Joints (folded, as tokenized): the partner's rotation with y and z negated.
    for joint in tok.joints:
        sign = {"x": 1.0, "y": -1.0, "z": -1.0}
        for axis in "xyz":
            np.testing.assert_allclose(
                b[f"{partner(joint)}.{axis}"],
                sign[axis] * a[f"{joint}.{axis}"],
                atol=1e-7,
                err_msg=f"{joint}.{axis}",
            )


def test_mirrored_self_made_dance_swaps_left_and_right():
    clip, _ = idle_ended_take(fps=30.0)
    check_mirrored_channels(clip)
    # The partner table is SMPL's left/right naming.
    names = dn.smpl_joint_names()
    assert [names[i] for i in dn.smpl_mirror_joints()] == [partner(n) for n in names]


def test_mirrored_real_take(shared_data):
    clip = dn.read_bvh(str(shared_data / "cmu" / "60_01_scaled.bvh")).resample(30.0)
    check_mirrored_channels(clip)
    # The heading flips sign: a dancer who turned left overall now turned right.
    tok = dn.Tokenizer()
    turn = tok.channel_values(clip)[:, 0].sum()
    assert tok.channel_values(dn.mirror_clip(clip))[:, 0].sum() == pytest.approx(-turn, abs=1e-6)
