"""The one floor rule and the one contact rule through the binding (dancelm_native
clip_floor, floor_of_series, foot_track, foot_contact) on self-made clips and on real CMU
and AIST++ takes (skipped with the reason when ../shared/data is absent)."""

import numpy as np
import pytest

import dancelm_native as dn
from dancelm_tools.motion_readers import read_amass_npz

NAMES = dn.smpl_joint_names()
FPS = 30.0


def rest_clip(frames: int, height: float):
    trans = np.zeros((frames, 3))
    trans[:, 1] = height
    return dn.Clip(FPS, trans, np.zeros((frames, 24, 3)))


def test_the_rules_constants_are_exported():
    assert set(dn.FLOOR_RULE) == {"still_speed_m_s", "band_m", "glitch_seconds"}
    rule = dn.CONTACT_RULE
    assert rule["enter_height_m"] < rule["exit_height_m"]
    assert rule["enter_speed_m_s"] < rule["exit_speed_m_s"]


def test_a_standing_body_is_on_its_floor_in_every_frame():
    clip = rest_clip(30, 1.3)
    floor = dn.clip_floor(clip)
    low, speed = dn.foot_track(clip)
    assert low.shape == (30, 2) and speed.shape == (30, 2)
    assert floor == pytest.approx(low.min(), abs=1e-12)
    assert dn.foot_contact(clip).all()
    assert not dn.foot_contact(clip, floor - 0.5).any()  # judged against a floor far below


def test_the_series_form_is_the_same_rule():
    clip = rest_clip(40, 0.9)
    low, speed = dn.foot_track(clip)
    pick = low.argmin(axis=1)
    t = np.arange(40)
    assert dn.floor_of_series(low[t, pick], speed[t, pick], FPS) == dn.clip_floor(clip)
    with pytest.raises(ValueError, match="3 speeds for 40 heights"):
        dn.floor_of_series(low[:, 0], speed[:3, 0], FPS)
    with pytest.raises(ValueError, match="lowest: expected a 1-D array"):
        dn.floor_of_series(low, speed[:, 0], FPS)


def _check_real_take(clip, lowest_floor, highest_floor):
    floor = dn.clip_floor(clip)
    low, speed = dn.foot_track(clip)
    labels = dn.foot_contact(clip).astype(bool)
    assert lowest_floor < floor < highest_floor
    # Not a bare minimum: real takes dip under their floor now and then.
    assert low.min() < floor
    # Both feet spend part of the take planted and part in the air.
    assert 0.2 < labels.mean() < 0.95
    assert labels.any(axis=0).all() and (~labels).any(axis=0).all()
    # Planted feet are low and slow; feet in the air are higher and faster.
    assert np.median(low[labels] - floor) < 0.03 < np.median(low[~labels] - floor)
    assert np.median(speed[labels]) < 0.2 < np.median(speed[~labels])


def test_a_cmu_salsa_take(shared_data):
    clip = dn.read_bvh(str(shared_data / "cmu" / "60_13_scaled.bvh")).resample(FPS)
    _check_real_take(clip, -0.15, 0.0)


def test_an_aistpp_take_stands_a_metre_up(shared_data):
    path = shared_data / "aistpp" / "gLO_sBM_cAll_d14_mLO0_ch09.npz"
    if not path.exists():
        pytest.skip(f"{path} is not there")
    _check_real_take(read_amass_npz(str(path)), 0.8, 1.3)
