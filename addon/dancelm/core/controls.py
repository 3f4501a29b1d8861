"""Controlled joints: what comes back exactly as keyed, and which keys the model sees clamped
(no bpy here, so it is testable in plain Python; SMPL names and parents are passed in, channel
names come from dancelm_native).

The model sees a controlled joint's keys as tokens (binned and clamped to the tokenizer's
per-channel range), but the result keeps the animator's own values:

- a controlled joint takes its keyed local rotation, and so do the dropped joints folded
  into it (docs/FORMAT.md 2.1: left_collar into left_shoulder, spine1 and spine2 into
  spine3), so its rotation relative to the nearest kept joint is the keyed one;
- "root" (the body's path: the root channels) takes the keyed translation and the keyed
  heading (the pelvis's twist about the vertical), over the generated tilt, unless the
  pelvis is controlled too, when the whole pelvis rotation is the keyed one.

The same rule picks the bones whose keys the add-on copies channel by channel
(bones_kept_as_keyed), so the keys of those bones are the animator's own values to float
precision, in their own rotation mode.
"""

from __future__ import annotations

import numpy as np

from .native_loader import native

ROOT = "root"


def folded_ancestors(joint: str, kept, names, parents) -> list:
    """The dropped SMPL joints between `joint` and its nearest kept ancestor (nearest
    first): their rotations fold into `joint` when tokenizing."""
    out = []
    p = parents[names.index(joint)]
    while p >= 0 and names[p] not in kept:
        out.append(names[p])
        p = parents[p]
    return out


def joints_kept_as_keyed(controlled, kept, names, parents) -> list:
    """SMPL joints whose local rotations are taken from the keys (see the module notes);
    "root" alone takes none whole (only its heading and translation)."""
    out = []
    for joint in controlled:
        if joint == ROOT:
            continue
        for j in [joint] + folded_ancestors(joint, kept, names, parents):
            if j not in out:
                out.append(j)
    return out


# --- rotation vectors (SMPL's axis-angle: axis x angle) ------------------------------------
def rotvec_to_matrix(v: np.ndarray) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    angle = np.linalg.norm(v, axis=-1, keepdims=True)
    axis = np.where(angle > 1e-12, v / np.where(angle > 1e-12, angle, 1.0), 0.0)
    x, y, z = axis[..., 0], axis[..., 1], axis[..., 2]
    c, s = np.cos(angle[..., 0]), np.sin(angle[..., 0])
    C = 1 - c
    m = np.empty(v.shape[:-1] + (3, 3))
    m[..., 0, 0] = c + x * x * C
    m[..., 0, 1] = x * y * C - z * s
    m[..., 0, 2] = x * z * C + y * s
    m[..., 1, 0] = y * x * C + z * s
    m[..., 1, 1] = c + y * y * C
    m[..., 1, 2] = y * z * C - x * s
    m[..., 2, 0] = z * x * C - y * s
    m[..., 2, 1] = z * y * C + x * s
    m[..., 2, 2] = c + z * z * C
    return m


def matrix_to_rotvec(m: np.ndarray) -> np.ndarray:
    """(N,3,3) -> (N,3), angles in [0, pi] (through the quaternion, stable near pi)."""
    from .rotations import matrix_to_quat

    q = matrix_to_quat(np.asarray(m, dtype=np.float64).reshape(-1, 3, 3))
    s = np.linalg.norm(q[:, 1:], axis=1)
    angle = 2.0 * np.arctan2(s, q[:, 0])
    scale = np.where(s > 1e-12, angle / np.where(s > 1e-12, s, 1.0), 2.0)
    return (q[:, 1:] * scale[:, None]).reshape(np.shape(m)[:-2] + (3,))


def heading(rotations_matrix: np.ndarray) -> np.ndarray:
    """Twist angle about SMPL's vertical (+Y) of (N,3,3) world rotations (swing-twist)."""
    from .rotations import matrix_to_quat

    q = matrix_to_quat(rotations_matrix)
    return 2.0 * np.arctan2(q[:, 2], q[:, 0])


def rotation_y(angle: np.ndarray) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    m = np.zeros(np.shape(angle) + (3, 3))
    m[..., 0, 0], m[..., 0, 2], m[..., 1, 1], m[..., 2, 0], m[..., 2, 2] = c, s, 1.0, -s, c
    return m


def keep_as_keyed(rotations, trans, keyed_rotations, keyed_trans, controlled, kept, names, parents):
    """(rotations (T,24,3), trans (T,3)) of a generated clip with the controlled parts put
    back to the keyed ones (see the module notes). Inputs are not modified."""
    rotations = np.array(rotations, dtype=np.float64)
    trans = np.array(trans, dtype=np.float64)
    keyed_rotations = np.asarray(keyed_rotations, dtype=np.float64)
    for joint in joints_kept_as_keyed(controlled, kept, names, parents):
        j = names.index(joint)
        rotations[:, j] = keyed_rotations[:, j]
    if ROOT in controlled:
        trans = np.array(keyed_trans, dtype=np.float64)
        if "pelvis" not in controlled:
            pelvis = names.index("pelvis")
            generated = rotvec_to_matrix(rotations[:, pelvis])
            turn = heading(rotvec_to_matrix(keyed_rotations[:, pelvis])) - heading(generated)
            rotations[:, pelvis] = matrix_to_rotvec(rotation_y(turn) @ generated)
    return rotations, trans


# --- keys outside the model's range --------------------------------------------------------
def channels_of(joint: str, channel_names) -> list:
    """Indices in `channel_names` (a spec's) of a controllable joint's channels ("root": the
    root channels), named as the native tokenizer names them (dancelm_native.channel_names)."""
    if joint == ROOT:
        own = native().channel_names([], root_channels=True)
    else:
        own = native().channel_names([joint], root_channels=False)
    index = {name: k for k, name in enumerate(channel_names)}
    return [index[name] for name in own if name in index]


def clamped_fractions(values: np.ndarray, channels, controlled) -> dict:
    """Per controlled joint with keys outside the model's range: the fraction of frames
    (rows of `values`, (T, channels) channel values) on which some channel of the joint
    lies outside its [lo, hi] (`channels`: the spec's list of {name, lo, hi}), and the
    channel that leaves it the furthest, with its range of values and the model's."""
    values = np.asarray(values, dtype=np.float64)
    names = [c["name"] for c in channels]
    out = {}
    for joint in controlled:
        ks = channels_of(joint, names)
        if not ks or values.shape[0] == 0:
            continue
        lo = np.array([channels[k]["lo"] for k in ks])
        hi = np.array([channels[k]["hi"] for k in ks])
        v = values[:, ks]
        outside = (v < lo) | (v > hi)
        frames = outside.any(axis=1)
        if not frames.any():
            continue
        excess = np.maximum(lo - v, v - hi).max(axis=0)
        worst = int(np.argmax(excess))
        out[joint] = {
            "fraction": float(frames.mean()),
            "frames": int(frames.sum()),
            "channel": names[ks[worst]],
            "min": float(v[:, worst].min()),
            "max": float(v[:, worst].max()),
            "lo": float(lo[worst]),
            "hi": float(hi[worst]),
        }
    return out


def clamp_warning(joint: str, found: dict, model_name: str) -> str:
    """The warning for one joint of clamped_fractions."""
    percent = 100.0 * found["fraction"]
    share = f"{percent:.0f}%" if percent >= 1 else f"{percent:.1f}%"
    return (
        f"controlled joint '{joint}': its keys leave the range of model {model_name} on {share} of "
        f"the generated frames ({found['frames']}); the model sees them clamped there "
        f"({found['channel']} spans {found['min']:.2f}..{found['max']:.2f}, the model "
        f"{found['lo']:.2f}..{found['hi']:.2f}), the keys stay as keyed"
    )
