"""Rotation conversions between Blender's pose-bone rotation modes and 3x3 matrices,
vectorised over frames with numpy (the Euler back-conversion, which uses Blender's mathutils
for its "compatible Euler" continuity, is rig_io.matrix_to_euler).

Blender's Euler order "XYZ" applies X first: R = Rz @ Ry @ Rx; in general the last letter's
rotation is leftmost. Quaternions are (w, x, y, z); axis-angle is (angle, x, y, z).
"""

from __future__ import annotations

import numpy as np

EULER_ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")


def _axis_rotation(axis: str, angles: np.ndarray) -> np.ndarray:
    c, s = np.cos(angles), np.sin(angles)
    m = np.zeros(angles.shape + (3, 3))
    i = "XYZ".index(axis)
    j, k = (i + 1) % 3, (i + 2) % 3
    m[..., i, i] = 1.0
    m[..., j, j] = c
    m[..., k, k] = c
    m[..., j, k] = -s
    m[..., k, j] = s
    return m


def euler_to_matrix(euler: np.ndarray, order: str) -> np.ndarray:
    """(N,3) Euler angles in Blender's `order` -> (N,3,3)."""
    euler = np.asarray(euler, dtype=np.float64)
    m = np.broadcast_to(np.eye(3), euler.shape[:-1] + (3, 3)).copy()
    for axis in order:  # the first axis is applied first, so it multiplies from the right
        m = _axis_rotation(axis, euler[..., "XYZ".index(axis)]) @ m
    return m


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """(N,4) quaternions (w,x,y,z), normalised here as Blender does when posing -> (N,3,3)."""
    q = np.asarray(q, dtype=np.float64)
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    q = np.where(norm > 1e-12, q / np.where(norm > 1e-12, norm, 1.0), np.array([1.0, 0, 0, 0]))
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    m = np.empty(q.shape[:-1] + (3, 3))
    m[..., 0, 0] = 1 - 2 * (y * y + z * z)
    m[..., 0, 1] = 2 * (x * y - w * z)
    m[..., 0, 2] = 2 * (x * z + w * y)
    m[..., 1, 0] = 2 * (x * y + w * z)
    m[..., 1, 1] = 1 - 2 * (x * x + z * z)
    m[..., 1, 2] = 2 * (y * z - w * x)
    m[..., 2, 0] = 2 * (x * z - w * y)
    m[..., 2, 1] = 2 * (y * z + w * x)
    m[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return m


def axis_angle_to_matrix(aa: np.ndarray) -> np.ndarray:
    """(N,4) Blender axis-angle (angle, x, y, z) -> (N,3,3). A zero axis is the identity."""
    aa = np.asarray(aa, dtype=np.float64)
    angle = aa[..., 0]
    axis = aa[..., 1:]
    norm = np.linalg.norm(axis, axis=-1, keepdims=True)
    unit = np.where(norm > 1e-12, axis / np.where(norm > 1e-12, norm, 1.0), 0.0)
    half = np.where(norm[..., 0] > 1e-12, angle / 2.0, 0.0)
    q = np.concatenate([np.cos(half)[..., None], unit * np.sin(half)[..., None]], axis=-1)
    return quat_to_matrix(q)


def matrix_to_quat(m: np.ndarray) -> np.ndarray:
    """(N,3,3) rotations -> (N,4) unit quaternions (w,x,y,z), w >= 0 (Shepperd's method)."""
    m = np.asarray(m, dtype=np.float64)
    flat = m.reshape(-1, 3, 3)
    q = np.empty((flat.shape[0], 4))
    tr = np.trace(flat, axis1=1, axis2=2)
    diag = np.stack([flat[:, 0, 0], flat[:, 1, 1], flat[:, 2, 2]], axis=1)
    case = np.where(tr > diag.max(axis=1), 3, diag.argmax(axis=1))
    for n, (r, c) in enumerate(zip(flat, case)):
        if c == 3:
            s = np.sqrt(max(tr[n] + 1.0, 0.0)) * 2
            q[n] = (
                0.25 * s,
                (r[2, 1] - r[1, 2]) / s,
                (r[0, 2] - r[2, 0]) / s,
                (r[1, 0] - r[0, 1]) / s,
            )
        else:
            i = c
            j, k = (i + 1) % 3, (i + 2) % 3
            s = np.sqrt(max(1.0 + r[i, i] - r[j, j] - r[k, k], 0.0)) * 2
            v = np.empty(4)
            v[0] = (r[k, j] - r[j, k]) / s
            v[1 + i] = 0.25 * s
            v[1 + j] = (r[j, i] + r[i, j]) / s
            v[1 + k] = (r[k, i] + r[i, k]) / s
            q[n] = v
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[q[:, 0] < 0] *= -1.0
    return q.reshape(m.shape[:-2] + (4,))


def continuous_quats(q: np.ndarray, previous: np.ndarray | None = None) -> np.ndarray:
    """Flips quaternions (N,4) so that consecutive ones lie in one hemisphere, starting from
    the hemisphere of `previous` (the key before the first, if any)."""
    q = np.array(q, dtype=np.float64)
    ref = None if previous is None else np.asarray(previous, dtype=np.float64)
    for n in range(q.shape[0]):
        if ref is not None and np.dot(q[n], ref) < 0:
            q[n] = -q[n]
        ref = q[n]
    return q


def quat_to_axis_angle(q: np.ndarray) -> np.ndarray:
    """(N,4) quaternions -> (N,4) Blender axis-angle (angle, x, y, z); the angle follows the
    quaternion's sign, so continuous quaternions give a continuous angle."""
    q = np.asarray(q, dtype=np.float64)
    w = np.clip(q[..., 0], -1.0, 1.0)
    angle = 2.0 * np.arccos(w)
    s = np.sqrt(np.maximum(1.0 - w * w, 0.0))
    axis = np.where(
        s[..., None] > 1e-9,
        q[..., 1:] / np.where(s > 1e-9, s, 1.0)[..., None],
        np.array([0.0, 1.0, 0.0]),
    )
    return np.concatenate([angle[..., None], axis], axis=-1)
