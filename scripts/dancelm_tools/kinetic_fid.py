"""FID_k and diversity of generated dances (scripts/evaluate.py), AIST++'s usual figures as
Bailando's code computes them (its `quantized_metrics`).

- Kinetic features of one window of motion (after Onuma et al., Bailando's
  `extract_kinetic_features`): per joint of the 24 SMPL joints' world positions, the mean
  squared horizontal speed, the mean squared vertical speed (y up) and the mean acceleration
  magnitude ("energy expenditure"): 72 numbers. Velocities are frame differences times fps,
  averaged over a centred window of +-SLIDING frames (Bailando's +-2 frames at 60 fps is
  +-1 at our 30), accelerations the differences of those.
- Windows: non-overlapping windows of `seconds` (default 4) of each clip; real windows from
  the split's clips, generated windows from the steering dances.
- Both sets normalised by the real set's per-feature mean and standard deviation
  (Bailando's `normalize`), then FID_k = |mu_r - mu_g|^2 + Tr(S_r + S_g - 2 (S_r S_g)^(1/2))
  (scipy's sqrtm, its imaginary rounding dropped; eps I added to both covariances when the
  product is singular). Few windows bias FID upwards: compare FIDs of equal set sizes only.
- Diversity: the mean Euclidean distance over all pairs of generated windows' normalised
  features (Bailando's `calculate_avg_distance`); the real windows' diversity beside it.

Names to import: kinetic_features, window_features, frechet_distance, diversity,
fid_report, SLIDING.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy import linalg

SLIDING = 1  # frames each side of the velocity average at 30 fps


def _smoothed(x: np.ndarray, half: int) -> np.ndarray:
    if half <= 0 or len(x) < 2 * half + 1:
        return x
    k = np.ones(2 * half + 1) / (2 * half + 1)
    pad = np.pad(x, [(half, half)] + [(0, 0)] * (x.ndim - 1), mode="edge")
    return np.apply_along_axis(lambda c: np.convolve(c, k, mode="valid"), 0, pad)


def kinetic_features(positions: np.ndarray, fps: float, sliding: int = SLIDING) -> np.ndarray:
    """(joints * 3,) kinetic features of (T, joints, 3) positions (module notes)."""
    p = np.asarray(positions, dtype=np.float64)
    if p.ndim != 3 or p.shape[2] != 3 or len(p) < 3:
        raise ValueError(f"kinetic features need (T >= 3, joints, 3) positions, got {p.shape}")
    v = np.diff(p, axis=0) * fps  # (T-1, J, 3)
    v = _smoothed(v.reshape(len(v), -1), sliding).reshape(v.shape)
    a = np.diff(v, axis=0) * fps
    horizontal = (v[..., 0] ** 2 + v[..., 2] ** 2).mean(axis=0)
    vertical = (v[..., 1] ** 2).mean(axis=0)
    expenditure = np.linalg.norm(a, axis=-1).mean(axis=0)
    return np.stack([horizontal, vertical, expenditure], axis=1).reshape(-1)


def window_features(clips: list, seconds: float) -> np.ndarray:
    """(windows, 72) features of every non-overlapping `seconds` window of the clips."""
    rows = []
    for clip in clips:
        pos = np.asarray(clip.joint_positions())
        w = max(3, int(round(seconds * clip.fps)))
        for a in range(0, len(pos) - w + 1, w):
            rows.append(kinetic_features(pos[a : a + w], clip.fps))
    return np.array(rows) if rows else np.zeros((0, 72))


def frechet_distance(x: np.ndarray, y: np.ndarray, eps: float = 1e-6) -> float:
    """Frechet distance between Gaussians fitted to the rows of x and of y."""
    mu1, mu2 = x.mean(axis=0), y.mean(axis=0)
    s1, s2 = np.atleast_2d(np.cov(x, rowvar=False)), np.atleast_2d(np.cov(y, rowvar=False))
    with warnings.catch_warnings():  # few windows: singular covariances are expected
        warnings.simplefilter("ignore")
        covmean = linalg.sqrtm(s1 @ s2)
        if not np.isfinite(covmean).all():
            off = np.eye(len(s1)) * eps
            covmean = linalg.sqrtm((s1 + off) @ (s2 + off))
    covmean = np.real(covmean)
    return float(np.sum((mu1 - mu2) ** 2) + np.trace(s1) + np.trace(s2) - 2 * np.trace(covmean))


def diversity(x: np.ndarray) -> float:
    """Mean Euclidean distance over all pairs of rows."""
    n = len(x)
    if n < 2:
        return float("nan")
    d = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=-1)
    return float(d[np.triu_indices(n, 1)].mean())


def normalise(real: np.ndarray, generated: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    mean, std = real.mean(axis=0), real.std(axis=0)
    return (real - mean) / (std + 1e-10), (generated - mean) / (std + 1e-10)


def fid_report(real_clips: list, generated_clips: list, seconds: float) -> dict:
    """FID_k and diversity of generated against real windows (module notes)."""
    real = window_features(real_clips, seconds)
    gen = window_features(generated_clips, seconds)
    if len(real) < 2 or len(gen) < 2:
        return {
            "skipped": f"fewer than two {seconds:g} s windows (real {len(real)}, "
            f"generated {len(gen)})"
        }
    r, g = normalise(real, gen)
    return {
        "fid_k": frechet_distance(r, g),
        "diversity": diversity(g),
        "real_diversity": diversity(r),
        "windows_real": int(len(real)),
        "windows_generated": int(len(gen)),
        "window_seconds": seconds,
        "features": "kinetic (per joint: mean squared horizontal and vertical speed, mean "
        "acceleration), normalised by the real windows' mean and std",
    }
