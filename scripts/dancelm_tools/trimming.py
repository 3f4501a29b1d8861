"""Trimming a take's idle ends: the T-pose, the jump out of it, and standing still.

Most motion-capture takes start (some also end) with frames that are not the motion: the
skeleton's rest T-pose (cgspeed's conversions put it in frame 0), a blend of a few frames
from it into the first real pose, and the performer standing still before starting and
after finishing. The rule (docs/TRAINING.md, section 1), on the take at its own frame rate:

1. A frame is a **T-pose** when both arms (shoulder to wrist) point within
   `TPOSE_MAX_DEG` (15 degrees) of the body's sideways axis, outwards (the axis from the
   right hip to the left hip, made horizontal).
2. A frame is a **jump** when the pose (every joint relative to the pelvis) moves faster
   than `JUMP_SPEED` (3 m/s, mean over the 24 joints) from the previous or to the next
   frame. Inside the takes of ../shared/data this speed is above 3 m/s in 0.3% of frames
   (99.9th percentile 4.5 m/s); the blend out of a T-pose runs at 6 to 50 m/s.
3. Leading frames are cut while they are a T-pose or a jump; so are trailing frames.
4. In what is left, the leading **still** stretch is the longest run of frames from its
   start within which no joint's world position spans more than `STILL_EXTENT` (10 cm,
   the diagonal of the box its positions fill); the trailing still stretch likewise, back
   from the end. Performers standing still span 1-8 cm over seconds; the motion starts
   where a joint leaves its box.
5. The still stretches are cut except their `keep_still` seconds (default 0.5) next to the
   motion, so the model still sees a body standing before it moves and after it stops. A
   take that is one still stretch throughout is motionless: nothing is kept.

`trim_range(clip)` returns the frames to keep; prepare_data.py slices the take before
resampling, so every subsampling phase of a take starts from the same trimmed motion.

Names to import: trim_range, tpose_frames, jump_frames, still_stretch, Trim, TPOSE_MAX_DEG,
JUMP_SPEED, STILL_EXTENT, KEEP_STILL.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import dancelm_native

TPOSE_MAX_DEG = 15.0
JUMP_SPEED = 3.0  # m/s, mean over the joints, relative to the pelvis
STILL_EXTENT = 0.10  # m, what any joint may span within a still stretch
KEEP_STILL = 0.5  # s of still frames kept next to the motion


@dataclass
class Trim:
    """Frames [start, stop) of a take of `frames` frames at `fps` are kept."""

    start: int
    stop: int
    frames: int
    fps: float
    head_pose: int = 0  # leading frames cut as T-pose or jump
    head_still: int = 0  # leading frames cut as still
    tail_pose: int = 0
    tail_still: int = 0

    @property
    def motionless(self) -> bool:
        return self.stop <= self.start

    def as_index(self) -> dict:
        """What the corpus index records about the trim (seconds of the source take)."""
        return {
            "start_s": round(self.start / self.fps, 4),
            "stop_s": round(self.stop / self.fps, 4),
            "source_s": round(self.frames / self.fps, 4),
            "cut_pose_s": round((self.head_pose + self.tail_pose) / self.fps, 4),
            "cut_still_s": round((self.head_still + self.tail_still) / self.fps, 4),
        }


_JOINTS = dancelm_native.smpl_joint_names()


def _joint(name: str) -> int:
    return _JOINTS.index(name)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def tpose_frames(positions: np.ndarray) -> np.ndarray:
    """(T,) bool: both arms within TPOSE_MAX_DEG of the body's outward sideways axis."""
    side = positions[:, _joint("left_hip")] - positions[:, _joint("right_hip")]
    side[:, 1] = 0.0
    side = _unit(side)
    cos_limit = np.cos(np.radians(TPOSE_MAX_DEG))
    left = _unit(positions[:, _joint("left_wrist")] - positions[:, _joint("left_shoulder")])
    right = _unit(positions[:, _joint("right_wrist")] - positions[:, _joint("right_shoulder")])
    return ((left * side).sum(-1) >= cos_limit) & ((right * -side).sum(-1) >= cos_limit)


def jump_frames(positions: np.ndarray, fps: float) -> np.ndarray:
    """(T,) bool: the pose moves faster than JUMP_SPEED from the previous or to the next frame."""
    pose = positions - positions[:, :1]
    step = np.linalg.norm(np.diff(pose, axis=0), axis=-1).mean(-1) * fps  # (T-1,)
    fast = step > JUMP_SPEED
    out = np.zeros(len(positions), dtype=bool)
    out[1:] |= fast
    out[:-1] |= fast
    return out


def still_stretch(positions: np.ndarray) -> int:
    """How many frames from the first no joint spans more than STILL_EXTENT within."""
    flat = positions.reshape(len(positions), -1)
    span = np.maximum.accumulate(flat, axis=0) - np.minimum.accumulate(flat, axis=0)
    extent = np.linalg.norm(span.reshape(len(positions), -1, 3), axis=-1).max(-1)  # growing
    return int(np.searchsorted(extent, STILL_EXTENT, side="left"))


def trim_range(clip, keep_still: float = KEEP_STILL) -> Trim:
    """The frames of `clip` (a dancelm_native.Clip at its own frame rate) that trimming keeps."""
    positions = np.asarray(clip.joint_positions())
    n, fps = len(positions), float(clip.fps)
    pose_idle = tpose_frames(positions) | jump_frames(positions, fps)
    a0 = 0
    while a0 < n and pose_idle[a0]:
        a0 += 1
    b0 = n
    while b0 > a0 and pose_idle[b0 - 1]:
        b0 -= 1
    head = still_stretch(positions[a0:b0])
    if head >= b0 - a0:  # never leaves its box: motionless
        return Trim(a0, a0, n, fps, head_pose=a0, head_still=b0 - a0, tail_pose=n - b0)
    tail = still_stretch(positions[a0:b0][::-1])
    keep = max(0, round(keep_still * fps))
    start = a0 + max(0, head - keep)
    stop = b0 - max(0, tail - keep)
    return Trim(
        start,
        stop,
        n,
        fps,
        head_pose=a0,
        head_still=start - a0,
        tail_pose=n - b0,
        tail_still=b0 - stop,
    )
