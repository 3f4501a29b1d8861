"""Statistics of motion, to compare generated dances with the data (scripts/evaluate.py).

All take a dancelm_native.Clip (SMPL space, Y up, metres) and use the native forward
kinematics for joint positions. Names to import: angular_speed, freeze_ratio, foot_skating,
jitter, window_features, clip_stats, NearestCentroid.
"""
from __future__ import annotations

import numpy as np

import dancelm_native

SMPL = dancelm_native.smpl_joint_names()
FEET = [SMPL.index("left_ankle"), SMPL.index("right_ankle")]


def axis_angle_to_matrices(v: np.ndarray) -> np.ndarray:
    """(..., 3) axis-angle -> (..., 3, 3) rotation matrices (Rodrigues)."""
    angle = np.linalg.norm(v, axis=-1, keepdims=True)
    axis = np.where(angle > 1e-12, v / np.maximum(angle, 1e-12), 0.0)
    x, y, z = axis[..., 0], axis[..., 1], axis[..., 2]
    zero = np.zeros_like(x)
    k = np.stack([zero, -z, y, z, zero, -x, -y, x, zero], axis=-1).reshape(*v.shape[:-1], 3, 3)
    a = angle[..., None]
    eye = np.broadcast_to(np.eye(3), k.shape)
    return eye + np.sin(a) * k + (1.0 - np.cos(a)) * (k @ k)


def angular_speed(clip, joints: list[int]) -> np.ndarray:
    """(T-1, len(joints)) geodesic speed of each joint's local rotation, degrees/s."""
    r = axis_angle_to_matrices(clip.rotations[:, joints])
    rel = np.einsum("tjab,tjac->tjbc", r[:-1], r[1:])  # R_t^T R_{t+1}
    cos = np.clip((np.trace(rel, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0)
    return np.degrees(np.arccos(cos)) * clip.fps


def _speeds(positions: np.ndarray, fps: float) -> np.ndarray:
    return np.linalg.norm(np.diff(positions, axis=0), axis=-1) * fps  # (T-1, J)


def freeze_ratio(positions: np.ndarray, fps: float, joints: list[int],
                 threshold: float = 0.05) -> float:
    """Fraction of 1 s windows in which the mean joint speed is below `threshold` m/s."""
    speed = _speeds(positions[:, joints], fps).mean(axis=1)
    w = max(1, int(round(fps)))
    n = len(speed) // w
    if n == 0:
        return float("nan")
    return float((speed[: n * w].reshape(n, w).mean(axis=1) < threshold).mean())


def foot_skating(positions: np.ndarray, fps: float, contact: float = 0.05) -> float:
    """Mean horizontal ankle speed (m/s) in frames where that ankle is within `contact` m
    of the floor; the floor is the 5th percentile of the lower ankle's height."""
    feet = positions[:, FEET]
    floor = np.percentile(feet[:, :, 1].min(axis=1), 5)
    horiz = np.linalg.norm(np.diff(feet[:, :, [0, 2]], axis=0), axis=-1) * fps  # (T-1, 2)
    low = feet[1:, :, 1] < floor + contact
    return float(horiz[low].mean()) if low.any() else float("nan")


def jitter(positions: np.ndarray, fps: float, joints: list[int]) -> float:
    """Mean magnitude of the joint positions' third derivative (jerk), m/s^3."""
    p = positions[:, joints]
    if len(p) < 4:
        return float("nan")
    jerk = np.diff(p, n=3, axis=0) * fps ** 3
    return float(np.linalg.norm(jerk, axis=-1).mean())


def window_features(clip, joints: list[int], seconds: float = 4.0) -> np.ndarray:
    """One feature row per non-overlapping window: each joint's mean angular speed, mean
    local rotation vector, and the root's mean horizontal speed and height spread."""
    w = max(2, int(round(seconds * clip.fps)))
    rows = []
    rot, trans = clip.rotations[:, joints], clip.trans
    speed = angular_speed(clip, joints)
    for a in range(0, clip.frames - w + 1, w):
        root_v = np.linalg.norm(np.diff(trans[a:a + w, [0, 2]], axis=0), axis=-1).mean() * clip.fps
        rows.append(np.concatenate([speed[a:a + w - 1].mean(axis=0),
                                    rot[a:a + w].mean(axis=0).ravel(),
                                    [root_v, trans[a:a + w, 1].std()]]))
    return np.array(rows).reshape(-1, len(joints) * 4 + 2)


def clip_stats(clip, joints: list[int]) -> dict:
    """Mean angular speed (deg/s), freeze ratio, foot skating (m/s), jitter (m/s^3)."""
    pos = clip.joint_positions()
    return {"frames": clip.frames,
            "angular_speed_deg_s": float(angular_speed(clip, joints).mean()),
            "freeze_ratio": freeze_ratio(pos, clip.fps, joints),
            "foot_skating_m_s": foot_skating(pos, clip.fps),
            "jitter_m_s3": jitter(pos, clip.fps, joints)}


class NearestCentroid:
    """Standardised nearest-centroid classifier (enough to show that genres separate)."""

    def fit(self, x: np.ndarray, labels: list[str]) -> "NearestCentroid":
        self.mean = x.mean(axis=0)
        self.std = x.std(axis=0) + 1e-9
        z = (x - self.mean) / self.std
        self.labels = sorted(set(labels))
        lab = np.array(labels)
        self.centroids = np.stack([z[lab == g].mean(axis=0) for g in self.labels])
        return self

    def predict(self, x: np.ndarray) -> list[str]:
        z = (x - self.mean) / self.std
        d = ((z[:, None, :] - self.centroids[None]) ** 2).sum(axis=-1)
        return [self.labels[i] for i in d.argmin(axis=1)]
