"""Readers for the SMPL motion datasets that come as Python files: AIST++ pickles and AMASS npz.

Both return a `dancelm_native.Clip` (docs/FORMAT.md section 1, "Clip": fps, root
translation (T,3) in metres, local rotations (T,24,3) axis-angle in SMPL order and SMPL's
frame, Y up).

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
import pickletools
import re
import zipfile

import numpy as np

import dancelm_native

AIST_FPS = 60.0

# AIST++ names: g<genre>_s<BM|FM>_c<camera>_d<dancer>_m<music>_ch<choreo>, e.g.
# gBR_sBM_cAll_d04_mBR0_ch01 (the AIST++ naming; docs/TRAINING.md, section 1).
AIST_NAME = re.compile(
    r"^g(?P<genre>[A-Z]{2})_s(?P<situation>BM|FM)_c(?P<camera>[A-Za-z0-9]+)_"
    r"d(?P<dancer>\d{2})_m(?P<music>[A-Z]{2}\d)_ch(?P<choreo>\d{2})$"
)


class MotionFileError(ValueError):
    """A motion file that cannot be read; the message names the file and the field."""


class _Refused:
    """Stands in for an allowed global that a pickle may name but must not call itself
    (numpy.ndarray: only _reconstruct's first argument in a real file)."""

    def __init__(self, source: str, name: str):
        self.source, self.name = source, name

    def __call__(self, *args, **kwargs):
        raise MotionFileError(
            f"{self.source}: refused pickle call of {self.name}: AIST++ files "
            f"only name it for numpy's own array reconstruction"
        )


def _numeric_dtype(dtype, source: str) -> np.dtype:
    """`dtype` if it is a plain number type (bool, int, float) with a size, else refused:
    object, string and structured arrays are not in AIST++ files, and object arrays of a
    claimed shape make numpy fill memory before it looks at any data."""
    if (
        not isinstance(dtype, np.dtype)
        or dtype.kind not in "biuf"
        or dtype.hasobject
        or dtype.fields is not None
        or dtype.subdtype is not None
        or dtype.itemsize == 0
    ):
        raise MotionFileError(
            f"{source}: refused pickled array of dtype {dtype!r}: AIST++ files hold "
            f"numeric arrays only"
        )
    return dtype


def _elements(shape, source: str) -> int:
    if not isinstance(shape, tuple) or not all(isinstance(d, int) and d >= 0 for d in shape):
        raise MotionFileError(f"{source}: refused pickled array shape {shape!r}")
    n = 1
    for d in shape:
        n *= d
    return n


class _CheckedArray(np.ndarray):
    """What _reconstruct makes during unpickling: before numpy takes the pickled state
    (shape, dtype, data) it checks that the data is all there, so a shape that lies never
    gets memory. Readers turn it into a plain ndarray (np.asarray)."""

    source = "pickle"

    def __setstate__(self, state):
        if not isinstance(state, tuple) or len(state) not in (4, 5):
            raise MotionFileError(f"{self.source}: refused pickled array state")
        shape, dtype, raw = state[-4], state[-3], state[-1]
        dtype = _numeric_dtype(dtype, self.source)
        if not isinstance(raw, (bytes, bytearray)):
            raise MotionFileError(
                f"{self.source}: refused pickled array data of type {type(raw).__name__}"
            )
        need = _elements(shape, self.source) * dtype.itemsize
        if need != len(raw):
            raise MotionFileError(
                f"{self.source}: a pickled array claims shape {shape} of {dtype} "
                f"({need} bytes) but holds {len(raw)} bytes"
            )
        super().__setstate__(state)


class RestrictedUnpickler(pickle.Unpickler):
    """Unpickler that admits only the globals AIST++ motion files contain, each checked.

    Plain containers, numbers and strings need no globals at all; numpy arrays need
    `_reconstruct`, `ndarray` and `dtype` (under numpy.core or numpy._core, depending on
    the numpy that wrote the file), numpy scalars need `scalar`, protocol 5 arrays
    `_frombuffer`, and protocol 2 byte strings `_codecs.encode`. None of these can run code
    chosen by the file, and each is wrapped so that it allocates only for data the file
    holds: `ndarray` cannot be called, arrays are numeric and their pickled shape must match
    their data (`_CheckedArray`), and `_codecs.encode` only turns text into latin-1 bytes.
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
        self._ndarray = _Refused(source, "numpy.ndarray")
        self._array_type = type("_CheckedArray", (_CheckedArray,), {"source": source})

    def find_class(self, module: str, name: str):
        if (module, name) not in self.ALLOWED:
            raise MotionFileError(
                f"{self.source}: refused to load pickle global '{module}.{name}': AIST++ "
                f"motion files contain only dicts, lists, numbers, strings and numpy arrays, "
                f"so this file is not one (and could run code)"
            )
        return getattr(self, "_" + name.lstrip("_"))

    def _reconstruct(self, subtype, shape, dtype_code):
        if subtype is not self._ndarray:
            raise MotionFileError(f"{self.source}: refused pickled array of type {subtype!r}")
        if _elements(shape, self.source) != 0:  # numpy pickles an empty array, then its state
            raise MotionFileError(
                f"{self.source}: refused pickled array reconstruction of shape {shape}"
            )
        return np.ndarray.__new__(self._array_type, shape, np.uint8)

    def _dtype(self, spec, align=False, copy=False):
        try:
            dtype = np.dtype(spec, align=bool(align), copy=bool(copy))
        except (TypeError, ValueError) as e:
            raise MotionFileError(f"{self.source}: refused pickled dtype {spec!r}: {e}") from None
        return _numeric_dtype(dtype, self.source)

    def _scalar(self, dtype, data=None):
        dtype = _numeric_dtype(dtype, self.source)
        if not isinstance(data, (bytes, bytearray)) or len(data) != dtype.itemsize:
            raise MotionFileError(f"{self.source}: refused pickled {dtype} scalar")
        return np.frombuffer(bytes(data), dtype=dtype)[0]

    def _frombuffer(self, buffer, dtype, shape, order):
        dtype = _numeric_dtype(dtype, self.source)
        data = bytes(buffer)
        if _elements(shape, self.source) * dtype.itemsize != len(data) or order not in ("C", "F"):
            raise MotionFileError(
                f"{self.source}: a pickled array claims shape {shape} of {dtype} "
                f"but holds {len(data)} bytes"
            )
        return np.frombuffer(data, dtype=dtype).reshape(shape, order=order).copy()

    def _encode(self, text, encoding="utf-8", errors="strict"):
        if not isinstance(text, str) or encoding not in ("latin1", "latin-1") or errors != "strict":
            raise MotionFileError(
                f"{self.source}: refused pickled _codecs.encode({type(text).__name__}, "
                f"{encoding!r})"
            )
        return text.encode("latin1")

    def persistent_load(self, pid):
        raise MotionFileError(f"{self.source}: refused pickle persistent id {pid!r}")


def restricted_load(path: str):
    """Unpickles `path` with RestrictedUnpickler; any failure is a MotionFileError.

    The opcodes are read once first (pickletools), which checks every length field against
    the bytes that follow it, so a length that lies is refused before the unpickler
    allocates for it."""
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as e:
        raise MotionFileError(f"{path}: cannot read: {e.strerror or e}") from None
    try:
        for _ in pickletools.genops(data):
            pass
    except Exception as e:  # a cut-off stream, a length beyond the end, an unknown opcode
        raise MotionFileError(f"{path}: not a readable pickle ({type(e).__name__}: {e})") from None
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


def _count_values(value, budget: int, path: str, field: str) -> None:
    """Refuses nested lists holding more than `budget` values: a pickle can list one row
    many times by reference, which converting to an array would copy out in full."""
    count, stack = 0, [value]
    while stack:
        item = stack.pop()
        if isinstance(item, (list, tuple)):
            count += len(item)
            if count > budget:
                raise MotionFileError(
                    f"{path}: field '{field}' holds more values than the file has "
                    f"bytes ({budget}): its rows are repeated references"
                )
            stack.extend(x for x in item if isinstance(x, (list, tuple)))


def _float_array(
    value, path: str, field: str, shape_text: str, ndim: int, budget: int | None = None
) -> np.ndarray:
    if not isinstance(value, np.ndarray) and not isinstance(value, (list, tuple)):
        raise MotionFileError(
            f"{path}: field '{field}' must be an array {shape_text}, got {type(value).__name__}"
        )
    if budget is not None and isinstance(value, (list, tuple)):
        _count_values(value, budget, path, field)
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise MotionFileError(f"{path}: field '{field}' is not numeric") from None
    if a.ndim != ndim:
        raise MotionFileError(
            f"{path}: field '{field}' must have shape {shape_text}, got {a.shape}"
        )
    if not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))[0]
        raise MotionFileError(
            f"{path}: field '{field}' has a NaN or infinite value at "
            f"index {tuple(int(i) for i in bad)}"
        )
    return a


def _make_clip(path: str, fps: float, trans: np.ndarray, rotations: np.ndarray):
    try:
        return dancelm_native.Clip(
            float(fps), np.ascontiguousarray(trans), np.ascontiguousarray(rotations)
        )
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
        raise MotionFileError(
            f"{path}: expected a dict with 'smpl_poses' and 'smpl_trans', got {type(data).__name__}"
        )
    for field in ("smpl_poses", "smpl_trans"):
        if field not in data:
            raise MotionFileError(
                f"{path}: missing field '{field}' (found {sorted(map(str, data))})"
            )
    budget = os.path.getsize(path)  # every value costs a pickle at least a byte
    poses = _float_array(data["smpl_poses"], path, "smpl_poses", "(N, 72)", 2, budget)
    trans = _float_array(data["smpl_trans"], path, "smpl_trans", "(N, 3)", 2, budget)
    if poses.shape[1] != 72:
        raise MotionFileError(
            f"{path}: field 'smpl_poses' must have shape (N, 72) "
            f"(24 joints x axis-angle), got {poses.shape}"
        )
    if trans.shape[1] != 3:
        raise MotionFileError(
            f"{path}: field 'smpl_trans' must have shape (N, 3), got {trans.shape}"
        )
    if trans.shape[0] != poses.shape[0]:
        raise MotionFileError(
            f"{path}: 'smpl_trans' has {trans.shape[0]} frames but "
            f"'smpl_poses' has {poses.shape[0]}"
        )
    if poses.shape[0] == 0:
        raise MotionFileError(f"{path}: 'smpl_poses' has no frames")
    if data.get("smpl_scaling") is not None:
        scaling = _float_array(
            np.atleast_1d(data["smpl_scaling"]), path, "smpl_scaling", "a scalar", 1, budget
        )
        if scaling.size != 1 or not scaling[0] > 0:
            raise MotionFileError(
                f"{path}: field 'smpl_scaling' must be one positive number, got {scaling.tolist()}"
            )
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


# The most values one npz field may hold: 100M (800 MB as float64), e.g. 156 columns of
# 640,000 frames (1.5 hours at 120 fps).
AMASS_MAX_VALUES = 100_000_000
# Deflate expands at most about 1032 to 1; a member claiming more than this over its
# compressed size is lying.
_DEFLATE_MAX_RATIO = 1100


def _npz_member(npz, key: str, path: str) -> np.ndarray:
    """One field of an npz archive. Its npy header is read and checked against the archive
    member first, so a shape that the member cannot hold is refused before numpy allocates
    for it; any error of the archive or the member is a MotionFileError naming the field."""
    name = key + ".npy"
    try:
        info = npz.zip.getinfo(name)
        if info.compress_type == zipfile.ZIP_STORED:
            holds = info.compress_size
        else:
            holds = min(info.file_size, _DEFLATE_MAX_RATIO * info.compress_size + 1024)
        with npz.zip.open(info) as member:
            version = np.lib.format.read_magic(member)
            if version == (1, 0):
                shape, _, dtype = np.lib.format.read_array_header_1_0(member)
            elif version == (2, 0):
                shape, _, dtype = np.lib.format.read_array_header_2_0(member)
            else:
                raise ValueError(f"npy format version {version} is not supported")
            header_bytes = member.tell()
        values = 1
        for d in shape:
            values *= d
        claimed = values * dtype.itemsize
        if dtype.hasobject:
            raise MotionFileError(
                f"{path}: field '{key}' is an object array (it would need pickle)"
            )
        if values > AMASS_MAX_VALUES or claimed > holds - header_bytes:
            raise MotionFileError(
                f"{path}: field '{key}' claims shape {tuple(shape)} of {dtype} ({claimed} bytes), "
                f"but its archive member holds {max(0, holds - header_bytes)} bytes"
                + (
                    f" and a field may hold at most {AMASS_MAX_VALUES} values"
                    if values > AMASS_MAX_VALUES
                    else ""
                )
            )
        return npz[key]
    except MotionFileError:
        raise
    except Exception as e:  # corrupt archives and members raise many kinds of errors
        raise MotionFileError(
            f"{path}: field '{key}' is not readable ({type(e).__name__}: {e})"
        ) from None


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
        with open(path, "rb") as f:
            magic = f.read(4)
    except OSError as e:
        raise MotionFileError(f"{path}: cannot read: {e.strerror or e}") from None
    if magic not in (b"PK\x03\x04", b"PK\x05\x06"):
        what = "a single .npy array" if magic == b"\x93NUM" else f"a file starting {magic!r}"
        raise MotionFileError(f"{path}: not a readable npz (expected a zip archive, got {what})")
    try:
        npz = np.load(path, allow_pickle=False)
    except Exception as e:  # a corrupt archive raises many kinds of errors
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
            raise MotionFileError(
                f"{path}: missing the frame rate (field 'mocap_framerate' or "
                f"'mocap_frame_rate'; found {sorted(keys)})"
            )
        poses_raw, trans_raw, fps_raw = [
            _npz_member(npz, key, path) for key in ("poses", "trans", fps_key)
        ]
    poses = _float_array(poses_raw, path, "poses", "(T, 72 or more)", 2)
    trans = _float_array(trans_raw, path, "trans", "(T, 3)", 2)
    fps_arr = _float_array(np.atleast_1d(fps_raw), path, fps_key, "a scalar", 1)
    if fps_arr.size != 1 or not fps_arr[0] > 0:
        raise MotionFileError(
            f"{path}: field '{fps_key}' must be one positive number, got {fps_arr.tolist()}"
        )
    if poses.shape[1] < 72:
        raise MotionFileError(
            f"{path}: field 'poses' must have at least 72 columns "
            f"(24 SMPL joints), got {poses.shape}"
        )
    if trans.shape[1] != 3:
        raise MotionFileError(f"{path}: field 'trans' must have shape (T, 3), got {trans.shape}")
    if trans.shape[0] != poses.shape[0]:
        raise MotionFileError(
            f"{path}: 'trans' has {trans.shape[0]} frames but 'poses' has {poses.shape[0]}"
        )
    if poses.shape[0] == 0:
        raise MotionFileError(f"{path}: 'poses' has no frames")
    rotations = np.zeros((poses.shape[0], 24, 3))
    body = 24 if poses.shape[1] == 72 else 22
    rotations[:, :body] = poses[:, : body * 3].reshape(-1, body, 3)
    rotations[:, 0] = _rotate_root(rotations[:, 0], _Z_UP_TO_Y_UP)
    trans = trans @ _Z_UP_TO_Y_UP.T
    return _make_clip(path, fps_arr[0], trans, rotations)
