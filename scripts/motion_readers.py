"""Readers for the SMPL motion datasets that come as Python files: AIST++ pickles and AMASS npz.

Both return a `dancelm_native.Clip` (DESIGN.md: fps, root translation (T,3) in metres, local
rotations (T,24,3) axis-angle in SMPL order and SMPL's frame, Y up).

Motion files are untrusted input:
- AIST++ pickles are read with `RestrictedUnpickler`, which admits only the globals that an
  AIST++ file needs (numpy arrays, dtypes and scalars, and `_codecs.encode`, which protocol 2
  pickles use for byte strings). Anything else (os.system, builtins.eval, ...) is refused
  *before* it can be called, so a malicious file runs nothing.
- AMASS npz files are read with `allow_pickle=False`.

Every error is a `MotionFileError` (a ValueError) that names the file and the field.

Names to import: read_aist_pickle, read_amass_npz, parse_aist_name, MotionFileError,
RestrictedUnpickler, AIST_FPS.
"""
from __future__ import annotations

import io
import os
import pickle
import re
import zipfile

import numpy as np

import dancelm_native

AIST_FPS = 60.0

# AIST++ names: g<genre>_s<BM|FM>_c<camera>_d<dancer>_m<music>_ch<choreo>, e.g.
# gBR_sBM_cAll_d04_mBR0_ch01 (../shared/data/README.md).
AIST_NAME = re.compile(
    r"^g(?P<genre>[A-Z]{2})_s(?P<situation>BM|FM)_c(?P<camera>[A-Za-z0-9]+)_"
    r"d(?P<dancer>\d{2})_m(?P<music>[A-Z]{2}\d)_ch(?P<choreo>\d{2})$")


class MotionFileError(ValueError):
    """A motion file that cannot be read; the message names the file and the field."""


class RestrictedUnpickler(pickle.Unpickler):
    """Unpickler that admits only the globals AIST++ motion files contain.

    Plain containers, numbers and strings need no globals at all; numpy arrays need
    `_reconstruct`, `ndarray` and `dtype` (under numpy.core or numpy._core, depending on
    the numpy that wrote the file), numpy scalars need `scalar`, and protocol 2 byte strings
    need `_codecs.encode`. None of these can run code chosen by the file.
    """

    ALLOWED = {
        ("numpy", "ndarray"),
        ("numpy", "dtype"),
        ("numpy.core.multiarray", "_reconstruct"),
        ("numpy._core.multiarray", "_reconstruct"),
        ("numpy.core.multiarray", "scalar"),
        ("numpy._core.multiarray", "scalar"),
        ("numpy.core.numeric", "_frombuffer"),
        ("numpy._core.numeric", "_frombuffer"),
        ("_codecs", "encode"),
    }

    def __init__(self, file, source: str):
        super().__init__(file)
        self.source = source

    def find_class(self, module: str, name: str):
        if (module, name) not in self.ALLOWED:
            raise MotionFileError(
                f"{self.source}: refused to load pickle global '{module}.{name}': AIST++ "
                f"motion files contain only dicts, lists, numbers, strings and numpy arrays, "
                f"so this file is not one (and could run code)")
        return super().find_class(module, name)

    def persistent_load(self, pid):
        raise MotionFileError(f"{self.source}: refused pickle persistent id {pid!r}")


def restricted_load(path: str):
    """Unpickles `path` with RestrictedUnpickler; any failure is a MotionFileError."""
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as e:
        raise MotionFileError(f"{path}: cannot read: {e.strerror or e}") from None
    try:
        return RestrictedUnpickler(io.BytesIO(data), path).load()
    except MotionFileError:
        raise
    except Exception as e:  # truncated or corrupt pickles raise many kinds of errors
        raise MotionFileError(f"{path}: not a readable pickle ({type(e).__name__}: {e})") from None


def parse_aist_name(name: str) -> dict | None:
    """Conditions of an AIST++ sequence name (extension and folders ignored):
    {'dancer': 'd04', 'genre': 'BR', 'music': 'mBR0'}, or None if it does not match."""
    stem = os.path.basename(name)
    for ext in (".pkl", ".pickle"):
        if stem.endswith(ext):
            stem = stem[: -len(ext)]
    m = AIST_NAME.match(stem)
    if not m:
        return None
    return {"dancer": "d" + m["dancer"], "genre": m["genre"], "music": "m" + m["music"]}


def _float_array(value, path: str, field: str, shape_text: str, ndim: int) -> np.ndarray:
    if not isinstance(value, np.ndarray) and not isinstance(value, (list, tuple)):
        raise MotionFileError(f"{path}: field '{field}' must be an array {shape_text}, "
                              f"got {type(value).__name__}")
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise MotionFileError(f"{path}: field '{field}' is not numeric") from None
    if a.ndim != ndim:
        raise MotionFileError(f"{path}: field '{field}' must have shape {shape_text}, "
                              f"got {a.shape}")
    if not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))[0]
        raise MotionFileError(f"{path}: field '{field}' has a NaN or infinite value at "
                              f"index {tuple(int(i) for i in bad)}")
    return a


def _make_clip(path: str, fps: float, trans: np.ndarray, rotations: np.ndarray):
    try:
        return dancelm_native.Clip(float(fps), np.ascontiguousarray(trans),
                                   np.ascontiguousarray(rotations))
    except ValueError as e:
        raise MotionFileError(f"{path}: {e}") from None


def read_aist_pickle(path: str):
    """An AIST++ motion pickle -> Clip at 60 fps.

    Fields: `smpl_poses` (N,72) axis-angle, `smpl_trans` (N,3), optional `smpl_scaling`
    (scalar or one-element array): translation in metres is smpl_trans / smpl_scaling.
    """
    path = os.fspath(path)
    data = restricted_load(path)
    if not isinstance(data, dict):
        raise MotionFileError(f"{path}: expected a dict with 'smpl_poses' and 'smpl_trans', "
                              f"got {type(data).__name__}")
    for field in ("smpl_poses", "smpl_trans"):
        if field not in data:
            raise MotionFileError(f"{path}: missing field '{field}' (found "
                                  f"{sorted(map(str, data))})")
    poses = _float_array(data["smpl_poses"], path, "smpl_poses", "(N, 72)", 2)
    trans = _float_array(data["smpl_trans"], path, "smpl_trans", "(N, 3)", 2)
    if poses.shape[1] != 72:
        raise MotionFileError(f"{path}: field 'smpl_poses' must have shape (N, 72) "
                              f"(24 joints x axis-angle), got {poses.shape}")
    if trans.shape[1] != 3:
        raise MotionFileError(f"{path}: field 'smpl_trans' must have shape (N, 3), "
                              f"got {trans.shape}")
    if trans.shape[0] != poses.shape[0]:
        raise MotionFileError(f"{path}: 'smpl_trans' has {trans.shape[0]} frames but "
                              f"'smpl_poses' has {poses.shape[0]}")
    if poses.shape[0] == 0:
        raise MotionFileError(f"{path}: 'smpl_poses' has no frames")
    if data.get("smpl_scaling") is not None:
        scaling = _float_array(np.atleast_1d(data["smpl_scaling"]), path, "smpl_scaling",
                               "a scalar", 1)
        if scaling.size != 1 or not scaling[0] > 0:
            raise MotionFileError(f"{path}: field 'smpl_scaling' must be one positive number, "
                                  f"got {scaling.tolist()}")
        trans = trans / scaling[0]
    return _make_clip(path, AIST_FPS, trans, poses.reshape(-1, 24, 3))


# AMASS is Z up; the Clip is SMPL's frame, Y up. This rotation (-90 degrees about X) takes
# AMASS world vectors to ours: (x, y, z) -> (x, z, -y).
_Z_UP_TO_Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def _rotate_root(root_aa: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """Left-multiplies each axis-angle root orientation (T,3) by a fixed rotation matrix."""
    out = np.empty_like(root_aa)
    for t, v in enumerate(root_aa):
        m = rotation @ np.asarray(dancelm_native.axis_angle_to_matrix(v))
        out[t] = dancelm_native.matrix_to_axis_angle(m)
    return out


def read_amass_npz(path: str):
    """An AMASS npz -> Clip at the file's frame rate, in SMPL's Y-up frame.

    Fields: `poses` (T, 72 | 156 | 165) axis-angle (root 0:3, body 3:66, then SMPL's hands
    or SMPL-H/X fingers), `trans` (T,3), frame rate under `mocap_framerate` (older releases)
    or `mocap_frame_rate` (newer). Body joints are poses[:, :66]; SMPL's hand joints
    (22, 23) come from poses[:, 66:72] only for 72-wide SMPL poses: in SMPL-H/X files those
    columns are finger joints, so the hands stay at rest.
    """
    path = os.fspath(path)
    try:
        npz = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as e:
        raise MotionFileError(f"{path}: not a readable npz ({type(e).__name__}: {e})") from None
    if not isinstance(npz, np.lib.npyio.NpzFile):
        raise MotionFileError(f"{path}: expected an npz archive, got a single array")
    with npz:
        keys = set(npz.files)
        if "poses" not in keys:
            raise MotionFileError(f"{path}: missing field 'poses' (found {sorted(keys)})")
        if "trans" not in keys:
            raise MotionFileError(f"{path}: missing field 'trans' (found {sorted(keys)})")
        fps_key = next((k for k in ("mocap_framerate", "mocap_frame_rate") if k in keys), None)
        if fps_key is None:
            raise MotionFileError(f"{path}: missing the frame rate (field 'mocap_framerate' or "
                                  f"'mocap_frame_rate'; found {sorted(keys)})")
        try:
            poses_raw, trans_raw, fps_raw = npz["poses"], npz["trans"], npz[fps_key]
        except ValueError as e:  # object arrays need pickle, which is refused
            raise MotionFileError(f"{path}: {e}") from None
    poses = _float_array(poses_raw, path, "poses", "(T, 72 or more)", 2)
    trans = _float_array(trans_raw, path, "trans", "(T, 3)", 2)
    fps_arr = _float_array(np.atleast_1d(fps_raw), path, fps_key, "a scalar", 1)
    if fps_arr.size != 1 or not fps_arr[0] > 0:
        raise MotionFileError(f"{path}: field '{fps_key}' must be one positive number, "
                              f"got {fps_arr.tolist()}")
    if poses.shape[1] < 72:
        raise MotionFileError(f"{path}: field 'poses' must have at least 72 columns "
                              f"(24 SMPL joints), got {poses.shape}")
    if trans.shape[1] != 3:
        raise MotionFileError(f"{path}: field 'trans' must have shape (T, 3), got {trans.shape}")
    if trans.shape[0] != poses.shape[0]:
        raise MotionFileError(f"{path}: 'trans' has {trans.shape[0]} frames but 'poses' has "
                              f"{poses.shape[0]}")
    if poses.shape[0] == 0:
        raise MotionFileError(f"{path}: 'poses' has no frames")
    rotations = np.zeros((poses.shape[0], 24, 3))
    body = 24 if poses.shape[1] == 72 else 22
    rotations[:, :body] = poses[:, : body * 3].reshape(-1, body, 3)
    rotations[:, 0] = _rotate_root(rotations[:, 0], _Z_UP_TO_Y_UP)
    trans = trans @ _Z_UP_TO_Y_UP.T
    return _make_clip(path, fps_arr[0], trans, rotations)
