"""FID_k and diversity (scripts/dancelm_tools/kinetic_fid.py) where the answer is known."""

import numpy as np
import pytest

import dancelm_native as dn
from dancelm_tools.kinetic_fid import (
    diversity,
    fid_report,
    frechet_distance,
    kinetic_features,
    window_features,
)

FPS = 30.0


def test_kinetic_features_of_a_joint_moving_at_constant_velocity():
    t = np.arange(60) / FPS
    pos = np.zeros((60, 24, 3))
    pos[:, 3, 0] = 2.0 * t  # 2 m/s horizontally
    pos[:, 5, 1] = 1.0 * t  # 1 m/s up
    f = kinetic_features(pos, FPS).reshape(24, 3)
    assert f[3] == pytest.approx([4.0, 0.0, 0.0], abs=1e-9)
    assert f[5] == pytest.approx([0.0, 1.0, 0.0], abs=1e-9)
    assert np.all(f[[0, 1, 2, 4]] == 0.0)
    swing = np.zeros((60, 24, 3))
    swing[:, 7, 2] = 0.2 * np.sin(2 * np.pi * t)
    assert kinetic_features(swing, FPS).reshape(24, 3)[7, 2] > 0.5  # it accelerates
    with pytest.raises(ValueError, match="kinetic features need"):
        kinetic_features(np.zeros((2, 24, 3)), FPS)


def test_fid_of_identical_sets_is_zero_and_grows_with_a_shift():
    rng = np.random.default_rng(1)
    x = rng.normal(size=(200, 6))
    assert frechet_distance(x, x) == pytest.approx(0.0, abs=1e-6)
    shifted = frechet_distance(x, x + np.array([3.0, 0, 0, 0, 0, 0]))
    assert shifted == pytest.approx(9.0, rel=1e-6)  # |mu difference|^2, same covariance
    wider = frechet_distance(x, 2 * x)  # same mean, twice the spread: Tr((s - 2s)^2) ~ 6
    assert wider == pytest.approx(6.0, rel=0.2)


def test_diversity_is_the_mean_pairwise_distance():
    x = np.array([[0.0, 0.0], [3.0, 4.0], [0.0, 0.0]])
    assert diversity(x) == pytest.approx((5 + 0 + 5) / 3)
    assert np.isnan(diversity(x[:1]))


def clips(seed, n, amplitude=1.0):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        rot = (
            amplitude * 0.3 * np.sin(np.arange(120)[:, None, None] / 7.0 + rng.normal(size=(24, 3)))
        )
        trans = np.zeros((120, 3))
        trans[:, 1] = 1.0
        out.append(dn.Clip(FPS, trans, rot))
    return out


def test_fid_report_of_the_same_clips_is_near_zero_and_of_other_motion_larger():
    real = clips(0, 6)
    assert window_features(real, 2.0).shape == (12, 72)
    same = fid_report(real, real, 2.0)
    assert same["fid_k"] == pytest.approx(0.0, abs=1e-3)
    assert same["diversity"] == pytest.approx(same["real_diversity"])
    other = fid_report(real, clips(1, 6, amplitude=3.0), 2.0)
    assert other["fid_k"] > 10.0
    assert "skipped" in fid_report(real, clips(2, 1)[:1], 10.0)
