"""Beat Alignment Score and tempo following (scripts/dancelm_tools/beat_alignment.py) on
self-made motion whose speed minima sit where we put them."""

import numpy as np
import pytest

from dancelm_tools.beat_alignment import (
    SIGMA_S,
    bas,
    beat_grid,
    clip_bas,
    dominant_period,
    follows_tempo,
    motion_beats,
    real_take_bas,
)

FPS = 30.0


def pulsing(bpm: float, first_beat_s: float, seconds: float, fps: float = FPS) -> np.ndarray:
    """(T, 24, 3) joints swinging so that their speed is lowest on every beat of the grid:
    position = A sin(pi (t - first_beat) / P) (a full swing per beat; speed |cos| is zero
    at the swing's ends, which fall on the beats)."""
    t = np.arange(int(round(seconds * fps))) / fps
    period = 60.0 / bpm
    x = 0.3 * np.cos(np.pi * (t - first_beat_s) / period)  # speed 0 at every beat
    pos = np.zeros((len(t), 24, 3))
    pos[:, :, 0] = x[:, None]
    pos[:, :, 1] = 1.0 + 0.01 * np.arange(24)[None, :]
    return pos


def test_bas_is_one_on_the_beats_and_falls_as_the_beats_move_off_them():
    music = np.array([1.0, 1.5, 2.0, 2.5])
    assert bas(music, music) == pytest.approx(1.0)
    off = bas(music, music + SIGMA_S)  # one sigma away: exp(-1/2)
    assert off == pytest.approx(np.exp(-0.5))
    assert bas(music, music + 0.25) < 1e-5
    assert bas(music, np.zeros(0)) == 0.0
    assert np.isnan(bas(np.zeros(0), music))


def test_beat_grid_holds_the_beats_of_the_span():
    g = beat_grid(120.0, 0.2, 0.0, 2.0)
    np.testing.assert_allclose(g, [0.2, 0.7, 1.2, 1.7])
    with pytest.raises(ValueError, match="bpm must be positive"):
        beat_grid(0.0, 0.0, 0.0, 1.0)


def test_motion_whose_speed_minima_sit_on_the_beats_scores_high_and_shifted_low():
    pos = pulsing(100.0, 0.31, 12.0)
    kin = motion_beats(pos, FPS)
    grid = beat_grid(100.0, 0.31, 0.0, 12.0)
    assert np.abs(kin[:, None] - grid[None, :]).min(axis=1).max() < 0.02
    on = clip_bas(pos, FPS, 100.0, 0.31)
    half_beat = clip_bas(pos, FPS, 100.0, 0.31 + 0.3)  # half a beat (0.6 s) off
    assert on > 0.9 and half_beat < 0.05


def test_dominant_period_and_tempo_following():
    for bpm in (80.0, 102.0, 135.0):
        period = dominant_period(pulsing(bpm, 0.1, 12.0), FPS)
        assert period == pytest.approx(60.0 / bpm, rel=0.02)
        assert follows_tempo(period, bpm)
    assert follows_tempo(2 * 60.0 / 90.0, 90.0)  # the double counts, as does the half
    assert follows_tempo(0.5 * 60.0 / 90.0, 90.0)
    assert not follows_tempo(1.2 * 60.0 / 90.0, 90.0)
    assert not follows_tempo(float("nan"), 90.0)
    still = np.zeros((120, 24, 3))
    assert np.isnan(dominant_period(still, FPS))


def test_a_real_take_is_fitted_on_one_half_and_scored_on_the_other():
    rng = np.random.default_rng(0)
    r = real_take_bas(pulsing(110.0, 0.2, 16.0), FPS, 110.0, rng)
    assert r["bas"] > 0.9  # the first half's phase holds on the second
    assert r["random_phase_bas"] < r["bas"]
    assert r["fitted_on_beats"] >= 10
    assert real_take_bas(pulsing(110.0, 0.2, 0.4), FPS, 110.0, rng) is None  # too short
