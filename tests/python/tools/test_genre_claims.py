"""The paper's genre claims as numbers (dancelm_tools/genre_claims.py): each statistic
measures what it says on motion made to have it, the report's pass rule follows the data's
ordering, and on real AIST++ takes (when ../shared/data is present) House bends the knees
and Waack circles the arms more than Pop does."""

import csv
import math

import numpy as np
import pytest

import dancelm_native as dn
from dancelm_tools.genre_claims import (
    arm_circles_per_s,
    claims_report,
    clip_claims,
    downward_strike_m_s,
    knee_bend_deg,
)

FPS = 30.0
NAMES = dn.smpl_joint_names()


def clip_with(frames=120, knees=0.0, shoulder_turns_per_s=0.0, swing=False, drop_every=0):
    """A standing clip with its knees bent by `knees` rad, its left arm turning about the
    forward axis (a circle in the frontal plane; with swing, back and forth over 90 deg),
    and, every drop_every frames, a drop of 0.2 m in 2 frames that rises back slowly."""
    rest = dn.Clip.at_rest(frames, FPS)
    trans = np.array(rest.trans, dtype=float) + [0.0, 1.0, 0.0]
    rot = np.array(rest.rotations, dtype=float)
    for knee in ("left_knee", "right_knee"):
        rot[:, NAMES.index(knee)] = [knees, 0.0, 0.0]
    t = np.arange(frames) / FPS
    if swing:
        angle = 0.5 * math.pi * np.sin(2 * math.pi * shoulder_turns_per_s * t)
    else:
        angle = 2 * math.pi * shoulder_turns_per_s * t
    rot[:, NAMES.index("left_shoulder")] = np.stack([0 * t, 0 * t, angle], axis=1)
    if drop_every:
        phase = np.arange(frames) % drop_every
        trans[:, 1] -= np.where(phase < 2, 0.1 * phase, 0.2 * (1 - (phase - 2) / (drop_every - 2)))
    return dn.Clip(FPS, trans, rot)


def test_knee_bend_is_the_knees_flexion():
    assert knee_bend_deg(clip_with(knees=0.0)) == pytest.approx(0.0, abs=1e-6)
    assert knee_bend_deg(clip_with(knees=1.0)) == pytest.approx(math.degrees(1.0), abs=0.1)


def test_arm_circles_count_turns_and_not_swings():
    def circles(**kw):
        c = clip_with(**kw)
        return arm_circles_per_s(np.asarray(c.joint_positions()), FPS)

    assert circles() == pytest.approx(0.0, abs=1e-6)
    # One turn a second of the left arm in the frontal plane; its sagittal projection
    # swings through the shoulder's axis and winds half as much or less.
    one = circles(shoulder_turns_per_s=1.0)
    assert 1.0 - 1e-6 <= one <= 1.6
    assert circles(shoulder_turns_per_s=2.0) == pytest.approx(2 * one, rel=0.05)
    assert circles(shoulder_turns_per_s=1.0, swing=True) < 0.05


def test_downward_strikes_are_fast_drops():
    still = clip_with()
    drops = clip_with(drop_every=10)
    for c, low, high in ((still, 0.0, 1e-6), (drops, 2.5, 3.5)):  # 0.1 m a frame at 30 fps
        assert low <= downward_strike_m_s(np.asarray(c.joint_positions()), FPS) <= high


def test_the_report_follows_the_data_ordering():
    real = {
        "house": [clip_with(knees=1.0)],
        "waack": [clip_with(shoulder_turns_per_s=1.0)],
        "krump": [clip_with(drop_every=10)],
        "pop": [clip_with(knees=0.2)],
    }
    r = claims_report(real, real)
    assert all(r[k]["passed"] and r[k]["rank_data"] == 1 for k in r), r
    flat = {g: [clip_with(knees=0.2)] for g in real}  # nothing told the genres apart
    r = claims_report(real, flat)
    assert all(r[k]["holds_in_data"] and not r[k]["passed"] for k in r)
    r = claims_report({g: real[g] for g in ("house", "pop")}, real)
    assert r["arm_circles_per_s"]["skipped"] and "passed" not in r["arm_circles_per_s"]
    assert set(clip_claims(real["pop"][0])) == set(r)


def test_house_and_waack_stand_out_in_real_takes(shared_data):
    manifest = shared_data / "aistpp_manifest.tsv"
    if not manifest.exists():
        pytest.skip(f"no AIST++ manifest at {manifest}")
    from dancelm_tools.motion_readers import read_amass_npz

    with open(manifest, newline="", encoding="utf-8") as f:
        rows = [r for r in csv.DictReader(f, delimiter="\t") if r["split"] == "train"]
    stats = {}
    for genre in ("gHO", "gWA", "gPO"):
        takes = [r for r in rows if r["genre"] == genre][:4]
        clips = [read_amass_npz(str(shared_data / "aistpp" / r["file"])) for r in takes]
        stats[genre] = [clip_claims(c.resample(FPS)) for c in clips]
    mean = lambda g, k: np.mean([s[k] for s in stats[g]])  # noqa: E731
    assert mean("gHO", "knee_bend_deg") > mean("gPO", "knee_bend_deg")
    assert mean("gWA", "arm_circles_per_s") > mean("gPO", "arm_circles_per_s")
