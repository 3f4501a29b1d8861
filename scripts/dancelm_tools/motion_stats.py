"""Statistics of motion, to compare generated dances with the data (scripts/evaluate.py).

All take a dancelm_native.Clip (SMPL space, Y up, metres) and use the native forward
kinematics for joint positions, and the native floor and contact rules (docs/TRAINING.md
"Floor and foot contact"). Names to import: angular_speed, freeze_ratio, foot_skating,
jitter, window_features, clip_stats, NearestCentroid; for plausibility (scripts/
plausibility.py): floor_height, foot_low_points, foot_contact, contact_speeds,
floating_frames, sunk_frames, penetration_depths, pfc, knee_flexion, FLOAT_HEIGHT,
SINK_DEPTH; for genre steering (genre_steering.py):
steering_features, ShrinkageLDA; take_of (the take a corpus clip comes from).
"""

from __future__ import annotations

import re

import numpy as np

import dancelm_native

SMPL = dancelm_native.smpl_joint_names()
FEET = [SMPL.index("left_ankle"), SMPL.index("right_ankle")]
KNEES = [SMPL.index("left_knee"), SMPL.index("right_knee")]
# Per foot, the two points it plants on: its ankle and its toe (SMPL's "foot" joint).
FOOT_POINTS = [
    [SMPL.index("left_ankle"), SMPL.index("left_foot")],
    [SMPL.index("right_ankle"), SMPL.index("right_foot")],
]
# Both feet's low points this far above the floor: the body floats (a jump lasts a few
# frames).
FLOAT_HEIGHT = 0.25
# The lower foot's low point this far under the floor: the body has sunk through it (the
# data's feet reach 0.1 m under their floor in under 0.5% of frames, docs/TRAINING.md).
SINK_DEPTH = 0.10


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


def floor_height(clip) -> float:
    """The floor a clip stands on, by the one floor rule (native, dancelm_native.clip_floor;
    docs/TRAINING.md "Floor and foot contact")."""
    return float(dancelm_native.clip_floor(clip))


def foot_low_points(clip) -> np.ndarray:
    """(T, 2) height of each foot's low point (the lower of its toe and its ankle less the
    ankle's rest height above the toe; native foot_track)."""
    return np.asarray(dancelm_native.foot_track(clip)[0])


def foot_contact(clip, floor: float | None = None) -> np.ndarray:
    """(T, 2) bool: the one contact rule's labels of the left and right foot against `floor`
    (the clip's own floor when None)."""
    return np.asarray(dancelm_native.foot_contact(clip, floor), dtype=bool)


def _foot_horizontal_speeds(positions: np.ndarray, fps: float, before=None) -> np.ndarray:
    """(T, 2) horizontal speed (m/s) of each foot, the slower of its ankle and toe (the point
    it plants on), by backward differences; `before` (the (24, 3) positions of the frame
    before the first) gives the first frame a speed, else it copies the second's."""
    p = positions[:, FOOT_POINTS]  # (T, 2 feet, 2 points, 3)
    if before is not None:
        p = np.concatenate([np.asarray(before)[None, FOOT_POINTS], p])
    v = np.linalg.norm(np.diff(p[..., [0, 2]], axis=0), axis=-1) * fps  # (T', 2, 2)
    v = v.min(axis=-1)
    if before is None:
        v = np.concatenate([v[:1], v]) if len(v) else np.zeros((len(positions), 2))
    return v


def contact_speeds(
    clip, floor: float, before: np.ndarray | None = None, positions: np.ndarray | None = None
) -> np.ndarray:
    """Horizontal speed (m/s) of each foot in each frame in which the contact rule says it is
    planted on `floor`: the skating of feet that should be still. `before` as in
    _foot_horizontal_speeds."""
    pos = np.asarray(clip.joint_positions()) if positions is None else positions
    return _foot_horizontal_speeds(pos, clip.fps, before)[foot_contact(clip, floor)]


def foot_skating(clip, floor: float | None = None) -> float:
    """Mean horizontal speed (m/s) of the feet while the contact rule says they are planted
    (the clip's own floor unless given); NaN without contact."""
    speeds = contact_speeds(clip, floor_height(clip) if floor is None else floor)
    return float(speeds.mean()) if len(speeds) else float("nan")


def floating_frames(low: np.ndarray, floor: float, height: float = FLOAT_HEIGHT) -> np.ndarray:
    """(T,) True where both feet's low points (foot_low_points) are more than `height` m
    above `floor`."""
    return low.min(axis=1) > floor + height


def sunk_frames(low: np.ndarray, floor: float, depth: float = SINK_DEPTH) -> np.ndarray:
    """(T,) True where the lower foot's low point is more than `depth` m below `floor`: the
    body has sunk through the floor (the mirror of floating_frames)."""
    return low.min(axis=1) < floor - depth


def penetration_depths(low: np.ndarray, floor: float) -> np.ndarray:
    """(T,) how far (m) the lower foot's low point is under `floor`, 0 on or above it."""
    return np.maximum(0.0, floor - low.min(axis=1))


def pfc(positions: np.ndarray, fps: float) -> float:
    """EDGE's Physical Foot Contact score of one clip (Tseng et al. 2023, as its code computes
    it): per frame, the root's acceleration (its upward part only when positive, the rest
    in full; divided by the clip's largest) times the left foot's and the right foot's
    horizontal displacement per frame (each the smaller of ankle and toe); the mean over
    frames, times 10,000. Low when whenever the root accelerates one foot is still. NaN for
    fewer than 3 frames or a root that never accelerates."""
    if len(positions) < 3:
        return float("nan")
    root_v = np.diff(positions[:, 0], axis=0) * fps
    root_a = np.diff(root_v, axis=0) * fps
    root_a[:, 1] = np.maximum(root_a[:, 1], 0.0)
    root_a = np.linalg.norm(root_a, axis=-1)
    if root_a.max() <= 0.0:
        return float("nan")
    root_a = root_a / root_a.max()
    feet = positions[:, FOOT_POINTS]  # (T, 2, 2, 3)
    step = np.linalg.norm(feet[2:, ..., [0, 2]] - feet[1:-1, ..., [0, 2]], axis=-1).min(axis=-1)
    return float((step[:, 0] * step[:, 1] * root_a).mean() * 10_000)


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
        "foot_skating_m_s": foot_skating(clip),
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
