"""The native beat tracker against an independent one, librosa's (librosa.beat.beat_track,
Ellis's dynamic programming over librosa's own onset envelope and tempo estimate), on the
same synthesised audio with known beats. A test of the scripts' environment only: the add-on
never uses librosa. Both are scored against the truth: the native tracker must be within
1% / 30 ms (as in test_beats.py), at least as close to the true tempo and beats as
librosa, and at the same metrical level."""

import fcntl
import os

import numpy as np
import pytest

import dancelm_native as dn
from dancelm_tools import synth_audio as sa

pytestmark = pytest.mark.after_librosa_warmup


@pytest.fixture(scope="module")
def librosa():
    """librosa, once scripts/test.sh's background compilation of its numba functions (which
    holds the lock file DANCELM_LIBROSA_WARMUP_LOCK names) is done: numba's cache is not
    safe to compile into from two processes at once."""
    lock = os.environ.get("DANCELM_LIBROSA_WARMUP_LOCK")
    if lock:
        with open(lock, "a") as f:
            fcntl.flock(f, fcntl.LOCK_EX)
            fcntl.flock(f, fcntl.LOCK_UN)
    return pytest.importorskip("librosa")


TRACKS = {
    "drums_118": lambda: sa.drums(118.0, 0.37, rate=22050),
    "drums_103.5_swing_noise": lambda: sa.drums(103.5, 0.8, swing=2 / 3, noise=0.04),
    "tonal_96.4": lambda: sa.tonal(96.4, 0.5),
    "drums_drift_110_to_124": lambda: sa.drums(110.0, 0.5, seconds=30, end_bpm=124.0),
}


def beat_errors(found: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """For each true beat, the distance to the nearest found beat (seconds)."""
    if found.size == 0:
        return np.full(truth.shape, np.inf)
    return np.array([np.min(np.abs(found - t)) for t in truth])


@pytest.mark.parametrize("name", sorted(TRACKS))
def test_native_tracker_matches_or_beats_librosa(name, librosa):
    track = TRACKS[name]()
    truth = track.beats[track.beats < len(track.samples) / track.rate - 0.25]
    ours = dn.track_beats(track.samples, track.rate)
    tempo, theirs = librosa.beat.beat_track(y=track.samples, sr=track.rate, units="time")
    their_bpm = float(np.atleast_1d(tempo)[0])

    our_tempo_error = abs(ours["bpm"] / track.bpm - 1)
    their_tempo_error = abs(their_bpm / track.bpm - 1)
    ours_err, theirs_err = beat_errors(ours["beats"], truth), beat_errors(theirs, truth)
    print(
        f"{name}: true {track.bpm:.2f} BPM; native {ours['bpm']:.2f} BPM, beats median "
        f"{1000 * np.median(ours_err):.1f} ms, max {1000 * ours_err.max():.1f} ms; librosa "
        f"{their_bpm:.2f} BPM, median {1000 * np.median(theirs_err):.1f} ms, max "
        f"{1000 * theirs_err.max():.1f} ms"
    )
    assert our_tempo_error < 0.01
    assert ours_err.max() < 0.030
    # librosa's tempo is one autocorrelation lag (no refinement): ours may not be worse.
    assert our_tempo_error <= their_tempo_error + 1e-3
    assert np.median(ours_err) <= np.median(theirs_err) + 0.005
    # The two find the same metrical level (librosa's beats may sit a constant 20-40 ms
    # off, or on the off-beat of a tonal track: its envelope has a hop of 23 ms).
    assert abs(their_bpm / ours["bpm"] - 1) < 0.02
