"""Trimming of T-pose, jump and still ends (scripts/dancelm_tools/trimming.py): a self-made take
is cut where the rule says, and real takes lose only their idle ends."""

import numpy as np
import pytest
from motion_fixtures import dance_pose, idle_ended_take, standing_pose

import dancelm_native as dn
from dancelm_tools.trimming import (
    STILL_EXTENT,
    jump_frames,
    still_stretch,
    tpose_frames,
    trim_range,
)

FPS = 120.0


def test_self_made_take_is_cut_where_the_rule_says():
    clip, parts = idle_ended_take(fps=FPS)
    positions = clip.joint_positions()
    tpose = tpose_frames(positions)
    assert tpose[slice(*parts["tpose"])].all() and not tpose[parts["tpose"][1] :].any()
    # The snap from the T-pose into the standing pose is one jump frame on each side.
    jumps = np.flatnonzero(jump_frames(positions, FPS))
    assert list(jumps) == [parts["tpose"][1] - 1, parts["tpose"][1]]

    t = trim_range(clip)
    assert t.frames == clip.frames and not t.motionless
    assert t.head_pose == parts["tpose"][1] + 1  # the T-pose and the jump out of it
    keep = round(0.5 * FPS)
    dance_start, dance_stop = parts["dance"]
    # The still stretch ends when a joint has left its 10 cm box, a few frames into the
    # dance (its hands start slowly): 0.5 s before that is kept, so 0.3-0.5 s of standing.
    assert dance_start - keep <= t.start <= dance_start - keep + round(0.2 * FPS)
    assert dance_stop + keep - round(0.2 * FPS) <= t.stop <= dance_stop + keep
    assert t.head_still == t.start - t.head_pose > 0.4 * FPS
    assert t.tail_pose == 0 and t.tail_still == clip.frames - t.stop > 1.4 * FPS
    # Nothing of the dance is lost; what is left of the ends is standing still.
    assert t.start < dance_start and t.stop > dance_stop
    kept = positions[t.start : t.stop]
    assert not tpose_frames(kept).any()
    assert still_stretch(kept) < dance_start - t.start + round(0.2 * FPS)

    record = t.as_index()
    assert record["start_s"] == pytest.approx(t.start / FPS, abs=1e-4)
    assert record["source_s"] == pytest.approx(clip.frames / FPS, abs=1e-4)
    assert record["cut_pose_s"] == pytest.approx((parts["tpose"][1] + 1) / FPS, abs=1e-4)


def test_keep_still_sets_how_much_standing_stays():
    clip, parts = idle_ended_take(fps=FPS)
    none_kept = trim_range(clip, keep_still=0.0)
    one_s = trim_range(clip, keep_still=1.0)
    default = trim_range(clip)
    assert none_kept.start - default.start == round(0.5 * FPS)
    assert default.stop - none_kept.stop == round(0.5 * FPS)
    # 1 s kept: at most the whole standing part, never the T-pose before it.
    assert one_s.start == max(parts["tpose"][1] + 1, default.start - round(0.5 * FPS))
    assert one_s.stop == default.stop + round(0.5 * FPS)
    # With nothing kept, the cut lands within 0.2 s after the dance starts.
    assert parts["dance"][0] <= none_kept.start <= parts["dance"][0] + round(0.2 * FPS)


def test_a_take_that_moves_throughout_is_not_cut():
    t = np.arange(int(3 * FPS)) / FPS
    trans = np.stack([np.zeros_like(t), np.full_like(t, 0.9), 0.5 * t], axis=1)
    clip = dn.Clip(FPS, trans, dance_pose(t + 0.25))
    trimmed = trim_range(clip)
    assert (trimmed.start, trimmed.stop) == (0, clip.frames)


def test_a_still_take_is_motionless_and_a_trailing_tpose_goes():
    n = int(3 * FPS)
    standing = np.repeat(standing_pose()[None], n, axis=0)
    trans = np.tile([0.0, 0.9, 0.0], (n, 1))
    trans[:, 0] += 0.02 * np.sin(np.linspace(0, 6, n))  # swaying by 4 cm: still
    still = trim_range(dn.Clip(FPS, trans, standing))
    assert still.motionless and still.start == still.stop

    clip, parts = idle_ended_take(fps=FPS, still_tail_s=0.2)
    tail_tpose = 30
    rotations = np.concatenate([clip.rotations, np.zeros((tail_tpose, 24, 3))])
    trans = np.concatenate([clip.trans, np.repeat(clip.trans[-1:], tail_tpose, 0)])
    t = trim_range(dn.Clip(FPS, trans, rotations))
    assert t.tail_pose == tail_tpose + 1  # the T-pose and the jump into it
    assert t.tail_still == 0  # 0.2 s of standing: all kept
    assert t.stop == parts["still_tail"][1] - 1


def test_real_takes_lose_only_their_idle_ends(shared_data):
    # 05_20_cgspeed-mb: cgspeed's rest T-pose in frame 0, then the dance at once.
    mb = dn.read_bvh(str(shared_data / "cmu" / "05_20_cgspeed-mb.bvh"))
    t = trim_range(mb)
    assert tpose_frames(mb.joint_positions()[:1])[0]
    assert 1 <= t.start <= 3 and t.stop == mb.frames  # 1/120 s each

    # 60_13 (salsa, held out for validation): a 4-frame blend into the first pose, a short
    # stand; the dance itself is untouched.
    salsa = dn.read_bvh(str(shared_data / "cmu" / "60_13_scaled.bvh"))
    t = trim_range(salsa)
    assert 4 <= t.head_pose <= 5
    assert t.start / salsa.fps < 0.25 and t.stop == salsa.frames

    # 16_01 (30 fps, CMU's ASF joint names): a jump with seconds of standing before and
    # after. Whatever moves the pelvis by more than 5 cm from its standing height (the
    # crouch, the flight, the landing) stays; each cut end spans less than 10 cm per joint.
    jump = dn.read_bvh(str(shared_data / "cmu_general" / "16_01.bvh"))
    t = trim_range(jump)
    positions = jump.joint_positions()
    height = jump.trans[:, 1]
    standing = np.median(height[:10])
    moved = np.flatnonzero(np.abs(height - standing) > 0.05)
    assert t.start <= moved[0] and t.stop > moved[-1]
    assert t.head_still / jump.fps > 1.0 and t.tail_still / jump.fps > 1.0
    for cut in (positions[: t.start], positions[t.stop :]):
        span = cut.max(axis=0) - cut.min(axis=0)
        assert np.linalg.norm(span, axis=-1).max() < STILL_EXTENT
    assert t.head_pose == t.tail_pose == 0  # no T-pose in this file
