"""Beats of the training data: the tempo from the AIST++ manifest, the phase from the motion.

AIST++ gives each take's song tempo (`bpm`) but not where its beats fall. Its dancers dance
on the beat, and AIST++'s own beat-alignment score defines the motion's beats as the
**kinematic beats**: the local minima of the joints' speed (the mean over the 24 SMPL joints
of each joint's world speed, smoothed by a Gaussian of `SMOOTH_S` = 5/60 s, the 5 frames at
60 fps of that score's code). The phase is fitted against the known beat period:

1. kinematic beats: every local minimum of the smoothed speed, at a sub-frame time (a
   parabola through the minimum and its neighbours), weighted by its **prominence** (how far
   the speed rises on both sides before the next minimum), so a deep stop counts more than
   a ripple;
2. each beat's phase against the period P = 60 / bpm is frac(t / P); the grid offset
   theta (where the beats fall, as a fraction of a beat) maximises the weighted mean of a von
   Mises kernel exp(KAPPA (cos 2 pi (phase - theta) - 1)) (KAPPA = 2.5: about a tenth of a
   beat wide), searched on a grid of 1/200 beat; a dancer stopping on every other beat
   (half time) fits the same grid;
3. the **fit** is how much better the beats line up with their own tempo than with wrong
   ones: the same beats are scored (step 2) at `NULL_RATIOS`, 37 tempi from 0.7x to 1.45x
   (none within 5% of 3/4, 1 or 4/3 of the true tempo), and the fit is the z-score of the
   true tempo's score against theirs. A short take has few beats and scores high by chance
   at any tempo; the z-score measures each take against its own chance. A take fits when
   fit >= `FIT_THRESHOLD` (3.0); one that does not becomes "no beat" and is reported.

Per frame the corpus stores (bpm, phase in [0, 1)), phase 0 on the beat, or (0, 0) for no
beat (docs/FORMAT.md section 3.1, `beats.f32`).

Names to import: joint_speed, kinematic_beats, fit_phase, take_beats, frame_beats, TakeBeats,
SMOOTH_S, KAPPA, NULL_RATIOS, FIT_THRESHOLD.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

SMOOTH_S = 5.0 / 60.0  # Gaussian sigma of the speed, seconds
KAPPA = 2.5  # von Mises concentration of the phase kernel
PHASE_STEPS = 200  # grid of the offset search, per beat
FIT_THRESHOLD = 3.0  # z-score at or above which a take's beats are used


def _null_ratios() -> np.ndarray:
    ratios = np.exp(np.linspace(math.log(0.7), math.log(1.45), 64))
    keep = np.ones(len(ratios), bool)
    for related in (0.75, 1.0, 4.0 / 3.0):
        keep &= np.abs(np.log(ratios / related)) > 0.05
    return ratios[keep]


NULL_RATIOS = _null_ratios()  # wrong tempi, as ratios of the true one


def joint_speed(positions: np.ndarray, fps: float, smooth_s: float = SMOOTH_S) -> np.ndarray:
    """Mean joint speed (m/s) between consecutive frames, Gaussian-smoothed: (T - 1,),
    sample k lies between frames k and k + 1 (time (k + 0.5) / fps)."""
    p = np.asarray(positions, dtype=np.float64)
    if p.ndim != 3 or p.shape[2] != 3:
        raise ValueError(f"joint positions must be (T, joints, 3), got {p.shape}")
    if len(p) < 3:
        raise ValueError(f"joint positions need at least 3 frames, got {len(p)}")
    v = np.linalg.norm(np.diff(p, axis=0), axis=2).mean(axis=1) * fps
    sigma = smooth_s * fps
    if sigma <= 0:
        return v
    r = int(math.ceil(4 * sigma))
    x = np.arange(-r, r + 1)
    k = np.exp(-0.5 * (x / sigma) ** 2)
    return np.convolve(np.pad(v, r, mode="edge"), k / k.sum(), mode="valid")


def kinematic_beats(speed: np.ndarray, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """(times in seconds, prominences in m/s) of the speed curve's local minima."""
    s = np.asarray(speed, dtype=np.float64)
    if len(s) < 3:
        return np.zeros(0), np.zeros(0)
    i = np.where((s[1:-1] < s[:-2]) & (s[1:-1] <= s[2:]))[0] + 1
    a, b, c = s[i - 1], s[i], s[i + 1]
    curvature = a - 2 * b + c
    offset = np.where(curvature > 0, 0.5 * (a - c) / np.where(curvature > 0, curvature, 1), 0.0)
    bounds = np.r_[0, i, len(s) - 1]
    prominence = np.array(
        [
            min(s[bounds[k] : i[k] + 1].max(), s[i[k] : bounds[k + 2] + 1].max()) - s[i[k]]
            for k in range(len(i))
        ]
    )
    return (i + offset + 0.5) / fps, prominence


def _scores(times: np.ndarray, weights: np.ndarray, bpm: float) -> np.ndarray:
    """The kernel score of every grid offset (PHASE_STEPS,) at this tempo."""
    phase = (times * bpm / 60.0) % 1.0
    theta = np.arange(PHASE_STEPS) / PHASE_STEPS
    kernel = np.exp(KAPPA * (np.cos(2 * np.pi * (phase[None, :] - theta[:, None])) - 1.0))
    return kernel @ weights / weights.sum()


@dataclass
class PhaseFit:
    offset: float  # where the beats fall, as a fraction of a beat (beat k at (k + offset) P)
    score: float  # the kernel score at the offset (0..1)
    fit: float  # z-score against the wrong tempi (nan without beats)
    beats: int  # kinematic beats used

    @property
    def fits(self) -> bool:
        return bool(self.fit >= FIT_THRESHOLD)


def fit_phase(times: np.ndarray, weights: np.ndarray, bpm: float) -> PhaseFit:
    """The grid offset of kinematic beats at a known tempo, and its fit (module docstring)."""
    if not bpm > 0:
        raise ValueError(f"bpm must be positive, got {bpm}")
    times = np.asarray(times, dtype=np.float64)
    weights = np.asarray(weights, dtype=np.float64)
    if len(times) < 2 or not weights.sum() > 0:
        return PhaseFit(0.0, 0.0, float("nan"), len(times))
    scores = _scores(times, weights, bpm)
    best = int(scores.argmax())
    # Refine the grid's offset: the weighted circular mean of the phases within a quarter
    # beat of it.
    phase = (times * bpm / 60.0) % 1.0
    near = np.abs((phase - best / PHASE_STEPS + 0.5) % 1.0 - 0.5) < 0.25
    z = np.sum(weights[near] * np.exp(2j * np.pi * phase[near]))
    offset = (np.angle(z) / (2 * np.pi)) % 1.0 if abs(z) > 0 else best / PHASE_STEPS
    null = np.array([_scores(times, weights, bpm * r).max() for r in NULL_RATIOS])
    spread = null.std()
    fit = (scores[best] - null.mean()) / spread if spread > 0 else float("nan")
    return PhaseFit(float(offset), float(scores[best]), float(fit), len(times))


@dataclass
class TakeBeats:
    """A take's beat grid: beat k at first_beat_s + k * 60 / bpm (seconds of the take)."""

    bpm: float
    first_beat_s: float
    fit: float
    score: float
    beats: int
    has_beat: bool

    def as_index(self) -> dict:
        return {
            "source": "kinematic",
            "bpm": self.bpm,
            "first_beat_s": round(self.first_beat_s, 4),
            "fit": None if math.isnan(self.fit) else round(self.fit, 3),
            "score": round(self.score, 4),
            "kinematic_beats": self.beats,
            "has_beat": self.has_beat,
        }


def take_beats(positions: np.ndarray, fps: float, bpm: float) -> TakeBeats:
    """The beat grid of a take from its joint positions (T, joints, 3) at `fps`."""
    times, weights = kinematic_beats(joint_speed(positions, fps), fps)
    f = fit_phase(times, weights, bpm)
    period = 60.0 / bpm
    return TakeBeats(float(bpm), f.offset * period, f.fit, f.score, f.beats, f.fits)


def frame_beats(beats: TakeBeats | None, start_s: float, frames: int, fps: float) -> np.ndarray:
    """(frames, 2) float32 of (bpm, phase in [0, 1)) for a clip whose frame 0 is at time
    `start_s` of its take; (0, 0) on every frame when there is no beat."""
    out = np.zeros((frames, 2), dtype=np.float32)
    if beats is None or not beats.has_beat:
        return out
    t = start_s + np.arange(frames) / fps
    phase = ((t - beats.first_beat_s) * beats.bpm / 60.0) % 1.0
    out[:, 0] = beats.bpm
    out[:, 1] = np.minimum(phase, np.nextafter(np.float32(1), np.float32(0)))
    return out
