"""Self-made SMPL takes for the trimming and augmentation tests: a T-pose, then standing
still, then a dance of swinging limbs that walks forward, then standing still again, at
120 fps like the CMU takes. Frame ranges are returned so tests know where each part lies."""

import numpy as np

import dancelm_native as dn

JOINTS = dn.smpl_joint_names()


def _j(name: str) -> int:
    return JOINTS.index(name)


def standing_pose() -> np.ndarray:
    """(24, 3) axis-angle: arms hanging down (SMPL's rest is a T-pose), knees soft."""
    pose = np.zeros((24, 3))
    pose[_j("left_shoulder")] = [0.0, 0.0, -1.2]  # +X arm turned down about Z
    pose[_j("right_shoulder")] = [0.0, 0.0, 1.2]
    pose[_j("left_knee")] = [0.1, 0.0, 0.0]
    pose[_j("right_knee")] = [0.1, 0.0, 0.0]
    return pose


def dance_pose(t: np.ndarray, seed: int = 0) -> np.ndarray:
    """(T, 24, 3): the standing pose plus limbs swinging at 1 Hz, zero swing at t = 0, 1, 2..."""
    rng = np.random.default_rng(seed)
    amp = np.zeros((24, 3))
    for name in (
        "left_hip",
        "right_hip",
        "left_knee",
        "right_knee",
        "left_shoulder",
        "right_shoulder",
        "left_elbow",
        "right_elbow",
        "spine1",
        "neck",
    ):
        amp[_j(name)] = rng.uniform(0.2, 0.6, size=3) * rng.choice([-1, 1], size=3)
    swing = np.sin(2 * np.pi * t)[:, None, None]
    return standing_pose()[None] + amp[None] * swing


def idle_ended_take(
    fps: float = 120.0,
    tpose_s: float = 0.1,
    still_head_s: float = 1.0,
    dance_s: float = 3.0,
    still_tail_s: float = 2.0,
    seed: int = 0,
):
    """(Clip, parts): parts maps 'tpose', 'still_head', 'dance', 'still_tail' to (start, stop)
    frame ranges. Standing still sways by 2 mm; the dance walks forward at 0.5 m/s."""
    counts = [round(s * fps) for s in (tpose_s, still_head_s, dance_s, still_tail_s)]
    bounds = np.cumsum([0] + counts)
    parts = {
        name: (int(a), int(b))
        for name, a, b in zip(
            ("tpose", "still_head", "dance", "still_tail"), bounds[:-1], bounds[1:]
        )
    }
    n = int(bounds[-1])
    t = np.arange(n) / fps
    rotations = np.zeros((n, 24, 3))
    trans = np.zeros((n, 3))
    trans[:, 1] = 0.9
    trans[:, 0] = 0.002 * np.sin(2 * np.pi * 0.3 * t)  # sway
    a, b = parts["still_head"][0], parts["dance"][0]
    rotations[a:b] = standing_pose()
    d0, d1 = parts["dance"]
    rotations[d0:d1] = dance_pose(t[d0:d1] - t[d0], seed)
    trans[d0:d1, 2] = 0.5 * (t[d0:d1] - t[d0])
    rotations[d1:] = rotations[d1 - 1]
    trans[d1:, 2] = trans[d1 - 1, 2]
    return dn.Clip(fps, trans, rotations), parts
