"""Statistics of motion, to compare generated dances with the data (scripts/evaluate.py).

All take a dancelm_native.Clip (SMPL space, Y up, metres) and use the native forward
kinematics for joint positions. Names to import: angular_speed, freeze_ratio, foot_skating,
jitter, window_features, clip_stats, NearestCentroid; for plausibility (scripts/
plausibility.py): floor_height, floating_frames, sunk_frames, knee_flexion, contact_speeds,
FLOAT_HEIGHT, CONTACT_HEIGHT; for genre steering (genre_steering.py):
steering_features, ShrinkageLDA; take_of (the take a corpus clip comes from).
"""

from __future__ import annotations

import re

import numpy as np

import dancelm_native

SMPL = dancelm_native.smpl_joint_names()
FEET = [SMPL.index("left_ankle"), SMPL.index("right_ankle")]
KNEES = [SMPL.index("left_knee"), SMPL.index("right_knee")]
# Both ankles this far above the floor: the body floats (a jump lasts a few frames).
FLOAT_HEIGHT = 0.25
# An ankle this close to the floor is in contact: it should not slide.
CONTACT_HEIGHT = 0.05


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


def freeze_ratio(
    positions: np.ndarray, fps: float, joints: list[int], threshold: float = 0.05
) -> float:
    """Fraction of 1 s windows in which the mean joint speed is below `threshold` m/s."""
    speed = _speeds(positions[:, joints], fps).mean(axis=1)
    w = max(1, int(round(fps)))
    n = len(speed) // w
    if n == 0:
        return float("nan")
    return float((speed[: n * w].reshape(n, w).mean(axis=1) < threshold).mean())


def foot_skating(
    positions: np.ndarray, fps: float, contact: float = CONTACT_HEIGHT, floor: float | None = None
) -> float:
    """Mean horizontal ankle speed (m/s) in frames where that ankle is within `contact` m
    of the floor; the floor is given, or the 5th percentile of the lower ankle's height."""
    if floor is None:
        floor = np.percentile(positions[:, FEET, 1].min(axis=1), 5)
    speeds = contact_speeds(positions, fps, floor, contact)
    return float(speeds.mean()) if len(speeds) else float("nan")


def contact_speeds(
    positions: np.ndarray,
    fps: float,
    floor: float,
    contact: float = CONTACT_HEIGHT,
    before: np.ndarray | None = None,
) -> np.ndarray:
    """Horizontal speed (m/s) of each ankle in each frame where it is within `contact` m of
    `floor` (its height at the frame), one value per ankle and frame. Speeds are frame
    differences; `before` (the (24, 3) positions of the frame before the first, e.g. the
    prompt's last) gives the first frame a speed too."""
    feet = positions[:, FEET]
    if before is not None:
        feet = np.concatenate([np.asarray(before)[None, FEET], feet])
    horiz = np.linalg.norm(np.diff(feet[:, :, [0, 2]], axis=0), axis=-1) * fps  # (T', 2)
    low = feet[1:, :, 1] < floor + contact
    return horiz[low]


def floor_height(positions: np.ndarray) -> float:
    """The floor a body stands on: the lowest ankle height over the given frames."""
    return float(positions[:, FEET, 1].min())


def floating_frames(
    positions: np.ndarray, floor: float, height: float = FLOAT_HEIGHT
) -> np.ndarray:
    """(T,) True where both ankles are more than `height` m above `floor`."""
    return positions[:, FEET, 1].min(axis=1) > floor + height


def sunk_frames(positions: np.ndarray, floor: float, depth: float = FLOAT_HEIGHT) -> np.ndarray:
    """(T,) True where the lowest ankle is more than `depth` m below `floor`: the body has
    sunk through the floor its prompt stood on (the mirror of floating_frames)."""
    return positions[:, FEET, 1].min(axis=1) < floor - depth


def knee_flexion(clip) -> np.ndarray:
    """(T, 2) flexion of the left and right knee in degrees: the angle through which the
    knee's local rotation swings the shank (knee -> ankle) away from its rest direction in
    the thigh's frame. 0 for a straight (rest) leg; a twist about the shank does not count."""
    offsets = np.asarray(dancelm_native.smpl_offsets())
    out = np.zeros((clip.frames, 2))
    for i, (knee, ankle) in enumerate(zip(KNEES, FEET)):
        d = offsets[ankle] / np.linalg.norm(offsets[ankle])
        r = axis_angle_to_matrices(clip.rotations[:, knee])
        out[:, i] = np.degrees(np.arccos(np.clip((r @ d) @ d, -1.0, 1.0)))
    return out


def jitter(positions: np.ndarray, fps: float, joints: list[int]) -> float:
    """Mean magnitude of the joint positions' third derivative (jerk), m/s^3."""
    p = positions[:, joints]
    if len(p) < 4:
        return float("nan")
    jerk = np.diff(p, n=3, axis=0) * fps**3
    return float(np.linalg.norm(jerk, axis=-1).mean())


def window_features(clip, joints: list[int], seconds: float = 4.0) -> np.ndarray:
    """One feature row per non-overlapping window: each joint's mean angular speed, mean
    local rotation vector, and the root's mean horizontal speed and height spread."""
    w = max(2, int(round(seconds * clip.fps)))
    rows = []
    rot, trans = clip.rotations[:, joints], clip.trans
    speed = angular_speed(clip, joints)
    for a in range(0, clip.frames - w + 1, w):
        root_v = (
            np.linalg.norm(np.diff(trans[a : a + w, [0, 2]], axis=0), axis=-1).mean() * clip.fps
        )
        rows.append(
            np.concatenate(
                [
                    speed[a : a + w - 1].mean(axis=0),
                    rot[a : a + w].mean(axis=0).ravel(),
                    [root_v, trans[a : a + w, 1].std()],
                ]
            )
        )
    return np.array(rows).reshape(-1, len(joints) * 4 + 2)


def clip_stats(clip, joints: list[int]) -> dict:
    """Mean angular speed (deg/s), freeze ratio, foot skating (m/s), jitter (m/s^3)."""
    pos = clip.joint_positions()
    return {
        "frames": clip.frames,
        "angular_speed_deg_s": float(angular_speed(clip, joints).mean()),
        "freeze_ratio": freeze_ratio(pos, clip.fps, joints),
        "foot_skating_m_s": foot_skating(pos, clip.fps),
        "jitter_m_s3": jitter(pos, clip.fps, joints),
    }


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


# Frequency bands (Hz) of the body's mean angular speed: the rhythm of a style.
SPEED_BANDS = ((0.25, 0.75), (0.75, 1.5), (1.5, 3.0), (3.0, 6.0), (6.0, 15.0))
# Joints whose height above the pelvis tells poses apart (arms up, a foot raised, bowing).
HEIGHT_JOINTS = [
    SMPL.index(n) for n in ("left_wrist", "right_wrist", "left_ankle", "right_ankle", "head")
]


def steering_features(
    clip,
    tokenizer,
    seconds: float = 4.0,
    stride_seconds: float | None = None,
    start: int = 0,
    stop: int | None = None,
) -> np.ndarray:
    """One feature row per window of `seconds` (every `stride_seconds`, default
    non-overlapping) within frames [start, stop): mean and spread of every token channel
    (the tokenizer's values: root steps and height, joint rotations with the heading
    removed, so the facing direction does not matter), mean and spread of each kept
    joint's angular speed, mean and spread of the height above the pelvis of the wrists,
    ankles and head, and the share of the body's speed signal in SPEED_BANDS."""
    stop = clip.frames if stop is None else min(stop, clip.frames)
    w = max(4, int(round(seconds * clip.fps)))
    step = w if stride_seconds is None else max(1, int(round(stride_seconds * clip.fps)))
    names = dancelm_native.smpl_joint_names()
    joints = [names.index(j) for j in tokenizer.joints]
    rows = []
    for a in range(start, stop - w + 1, step):
        part = clip.slice(a, a + w)
        values = np.asarray(tokenizer.channel_values(part))[1:]  # frame 0's steps are 0
        speed = angular_speed(part, joints)
        pos = part.joint_positions()
        height = pos[:, HEIGHT_JOINTS, 1] - pos[:, :1, 1]
        body = speed.mean(axis=1)
        power = np.abs(np.fft.rfft(body - body.mean())) ** 2
        freq = np.fft.rfftfreq(len(body), 1.0 / clip.fps)
        bands = [power[(freq >= lo) & (freq < hi)].sum() for lo, hi in SPEED_BANDS]
        share = np.log(np.array(bands) + 1e-6) - np.log(power.sum() + 1e-6)
        rows.append(
            np.concatenate(
                [
                    values.mean(axis=0),
                    values.std(axis=0),
                    speed.mean(axis=0),
                    speed.std(axis=0),
                    height.mean(axis=0),
                    height.std(axis=0),
                    share,
                ]
            )
        )
    width = 2 * tokenizer.channels + 2 * len(joints) + 2 * len(HEIGHT_JOINTS) + len(SPEED_BANDS)
    return np.array(rows).reshape(-1, width)


class ShrinkageLDA:
    """Linear discriminant analysis on standardised features with the pooled within-class
    covariance shrunk towards the identity, S = (1 - shrink) S_w + shrink I, and equal
    class priors (a rare class is not out-voted by a common one). With shrink = 1 it is
    the nearest-centroid rule; smaller values let correlated features count once."""

    def __init__(self, shrink: float = 0.2):
        self.shrink = shrink

    def fit(self, x: np.ndarray, labels: list[str]) -> "ShrinkageLDA":
        self.mean = x.mean(axis=0)
        self.std = x.std(axis=0) + 1e-9
        z = (x - self.mean) / self.std
        self.labels = sorted(set(labels))
        lab = np.array(labels)
        centroids = np.stack([z[lab == g].mean(axis=0) for g in self.labels])
        within = np.concatenate([z[lab == g] - centroids[i] for i, g in enumerate(self.labels)])
        cov = within.T @ within / len(within)
        cov = (1.0 - self.shrink) * cov + self.shrink * np.eye(len(cov))
        self.directions = np.linalg.solve(cov, centroids.T)  # (features, classes)
        self.offsets = -0.5 * np.einsum("cf,fc->c", centroids, self.directions)
        return self

    def predict(self, x: np.ndarray) -> list[str]:
        z = (x - self.mean) / self.std
        return [self.labels[i] for i in (z @ self.directions + self.offsets).argmax(axis=1)]


def take_of(clip: dict) -> str:
    """The take a corpus clip comes from, so that related clips are held out together:
    a CMU file stem's subject_take (05_20 for both 05_20_cgspeed-daz and -mb, two
    conversions of one capture; 60_13 for 60_13_scaled), otherwise the clip's name; the
    #part suffix of a clip cut into parts is dropped."""
    name = clip["name"].split("#")[0]
    m = re.match(r"^(\d+_[^_]+)", name)
    return m.group(1) if m else name
