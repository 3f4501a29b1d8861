"""Plausibility figures (scripts/dancelm_tools/plausibility.py,
scripts/dancelm_tools/motion_stats.py) on self-made clips with known answers: floating, knee
flexion, foot skating, joint speed, freezing, and the demo's arm gesture."""

import math

import numpy as np
import pytest

import dancelm_native as dn
from dancelm_tools.motion_stats import SINK_DEPTH, floor_height, knee_flexion, pfc
from dancelm_tools.plausibility import (
    ARM_JOINTS,
    data_figures,
    demo_arm_clip,
    motion_figures,
    rig_standing_height,
    summarise,
)

NAMES = dn.smpl_joint_names()
FPS = 30.0
ALL = list(range(24))


def standing(frames, lift=0.0, walk=(0.0, 0.0)):
    """A body at rest standing as the add-on's rig stands, `lift` metres up, moving
    horizontally at `walk` (x, z) m/s."""
    t = np.arange(frames) / FPS
    trans = np.stack(
        [walk[0] * t, np.full(frames, rig_standing_height() + lift), walk[1] * t], axis=1
    )
    return dn.Clip(FPS, trans, np.zeros((frames, 24, 3)))


def figures(clip, prompt):
    floor = floor_height(prompt)  # the one floor rule
    return summarise([motion_figures(clip, floor, ALL, before=prompt.joint_positions()[-1])])


def test_a_body_half_a_metre_up_floats_in_every_frame():
    prompt = standing(30)
    assert figures(standing(60, lift=0.5), prompt)["floating_fraction"] == 1.0
    assert figures(standing(60, lift=0.2), prompt)["floating_fraction"] == 0.0
    # Up 0.5 m in 15 of 60 frames: a quarter.
    clip = standing(60)
    trans = np.array(clip.trans)
    trans[20:35, 1] += 0.5
    s = figures(dn.Clip(FPS, trans, np.zeros((60, 24, 3))), prompt)
    assert s["floating_fraction"] == pytest.approx(0.25)
    assert s["sinking_fraction"] == 0.0


def test_a_body_sunk_through_the_floor_is_counted_as_sinking_not_floating():
    prompt = standing(30)
    s = figures(standing(60, lift=-0.5), prompt)
    assert s["sinking_fraction"] == 1.0 and s["floating_fraction"] == 0.0
    assert s["penetration_m"] == pytest.approx(0.5, abs=1e-9)
    shallow = figures(standing(60, lift=-SINK_DEPTH / 2), prompt)
    assert shallow["sinking_fraction"] == 0.0
    assert shallow["penetration_m"] == pytest.approx(SINK_DEPTH / 2, abs=1e-9)
    assert figures(standing(60), prompt)["penetration_m"] == pytest.approx(0.0, abs=1e-12)


def test_straight_legs_have_no_knee_flexion_and_a_bent_knee_its_angle():
    assert np.abs(knee_flexion(standing(5))).max() < 1e-6
    rot = np.zeros((3, 24, 3))
    rot[:, NAMES.index("left_knee")] = [math.radians(90), 0, 0]  # flexion, left
    rot[:, NAMES.index("right_knee")] = [math.radians(40), 0, 0]  # flexion, right
    shank = np.asarray(dn.smpl_offsets())[NAMES.index("right_ankle")]
    twist = shank / np.linalg.norm(shank) * math.radians(50)
    rot[2, NAMES.index("right_knee")] = twist  # a twist about the shank is not flexion
    k = knee_flexion(dn.Clip(FPS, np.zeros((3, 3)), rot))
    # The rest shank is not exactly perpendicular to the x axis: within a degree.
    assert k[:, 0] == pytest.approx([90, 90, 90], abs=1.0)
    assert k[:2, 1] == pytest.approx([40, 40], abs=1.0)
    assert k[2, 1] == pytest.approx(0.0, abs=1e-6)
    s = figures(standing(30), standing(10))
    assert s["knee_flexion_median_deg"] == pytest.approx(0.0, abs=1e-6)


def slide_after_standing(still: int, frames: int, speed) -> "dn.Clip":
    """Standing still for `still` frames, then the whole body sliding at `speed` (x, z) m/s."""
    clip = standing(still + frames)
    trans = np.array(clip.trans)
    t = np.maximum(0, np.arange(still + frames) - still + 1) / FPS
    trans[:, 0] += speed[0] * t
    trans[:, 2] += speed[1] * t
    return dn.Clip(FPS, trans, np.zeros((still + frames, 24, 3)))


def test_feet_sliding_at_a_known_speed():
    # Both feet planted, then the whole body sliding at 0.5 m/s (0.3 along x, 0.4 along z):
    # slower than the contact rule's exit speed, so the feet stay planted and skate.
    clip = slide_after_standing(5, 40, (0.3, 0.4))
    s = figures(clip, standing(10))
    assert s["contact_fraction"] == 1.0
    assert s["foot_skating_m_s"] == pytest.approx(0.5 * 40 / 45, rel=1e-9)
    # Sliding faster than the exit speed is no longer contact: its feet are not planted.
    fast = figures(slide_after_standing(5, 40, (1.2, 1.6)), standing(10))
    assert fast["contact_fraction"] < 0.2
    still = figures(standing(45), standing(10))
    assert still["foot_skating_m_s"] == pytest.approx(0.0, abs=1e-12)
    # Floating feet are not in contact, so they do not skate.
    up = figures(standing(45, lift=0.5, walk=(1.0, 0.0)), standing(10))
    assert up["contact_fraction"] == 0.0 and math.isnan(up["foot_skating_m_s"])


def test_pfc_is_zero_for_planted_feet_and_grows_when_both_slide_as_the_root_accelerates():
    t = np.arange(60) / FPS
    still = standing(60)
    assert math.isnan(pfc(np.asarray(still.joint_positions()), FPS))  # never accelerates
    accel = dn.Clip(FPS, np.stack([0.5 * t**2, np.full(60, 1.0), 0 * t], 1), np.zeros((60, 24, 3)))
    pos = np.asarray(accel.joint_positions())
    # Both feet move with the root: per frame a displacement of a * t / fps each.
    step = np.abs(np.diff(pos[1:, 0, 0]))
    want = (step**2).mean() * 10_000  # the root's acceleration is constant: 1 once scaled
    assert pfc(pos, FPS) == pytest.approx(want, rel=1e-6)
    # One foot held still (the left leg's ankle and toe pinned): the product is zero.
    pinned = pos.copy()
    for j in (NAMES.index("left_ankle"), NAMES.index("left_foot")):
        pinned[:, j] = pinned[0, j]
    assert pfc(pinned, FPS) == pytest.approx(0.0, abs=1e-12)


def test_joint_speed_and_freezing():
    rot = np.zeros((61, 24, 3))
    rot[:, NAMES.index("left_elbow"), 1] = np.radians(90.0) * np.arange(61) / FPS  # 90 deg/s
    clip = dn.Clip(FPS, standing(61).trans, rot)
    elbow = [NAMES.index("left_elbow")]
    s = summarise([motion_figures(clip, 0.0, elbow)])
    assert s["angular_speed_deg_s"] == pytest.approx(90.0, rel=1e-6)
    assert summarise([motion_figures(standing(90), 0.0, ALL)])["freeze_ratio"] == 1.0
    assert (
        summarise([motion_figures(standing(90, walk=(1.0, 0.0)), 0.0, ALL)])["freeze_ratio"] == 0.0
    )


def test_data_figures_cut_clips_into_prompt_and_continuation():
    # 30 + 60 frames standing, then 30 + 60 frames half a metre up: each piece's floor is
    # its own prompt's, so neither piece floats.
    a, b = standing(90), standing(90, lift=0.5)
    joined = dn.concatenate([a, b])
    s = data_figures([joined], prompt_frames=30, frames=60, joints=ALL)
    assert s["frames"] == 120 and s["floating_fraction"] == 0.0
    # The same clip judged against the first floor floats in its second half.
    pooled = figures(joined.slice(30, 180), a.slice(0, 30))
    assert pooled["floating_fraction"] == pytest.approx(90 / 150)


def test_the_demo_gesture_moves_only_the_arms_from_the_sides_to_above_the_shoulders():
    clip = demo_arm_clip(90, FPS)
    rot = np.asarray(clip.rotations)
    arms = [NAMES.index(j) for j in ARM_JOINTS]
    others = [j for j in range(24) if j not in arms]
    assert np.abs(rot[:, others]).max() == 0.0
    pos = clip.joint_positions()
    sh, wr = NAMES.index("left_shoulder"), NAMES.index("left_wrist")
    assert pos[0, wr, 1] < pos[0, sh, 1] - 0.2  # hanging at the side
    assert pos[60, wr, 1] > pos[60, sh, 1]  # raised after 1.5 s
    rwr = NAMES.index("right_wrist")
    np.testing.assert_allclose(pos[:, wr, 1], pos[:, rwr, 1], atol=0.02)  # mirrored
    assert pos[:, wr, 0].min() > 0 > pos[:, rwr, 0].max()  # left arm on the left (+x)
    # Standing as the rig stands: the lowest joint 2 cm above y = 0.
    assert pos[0, :, 1].min() == pytest.approx(0.02)
    # Keyed every 10 frames: the shoulder's key at frame 0 is 70 degrees down about -z.
    assert rot[0, NAMES.index("left_shoulder")] == pytest.approx([0, 0, -math.radians(70)])
