"""The Python motion readers fuzzed with mutated real-format files (hypothesis).

AIST++ pickles (the shared sample.pkl and self-made ones in protocols 2, 4 and 5) and AMASS
npz archives (self-made in AMASS's layout, stored and compressed) are mutated byte-wise and
with format-aware splices (pickle opcodes that call globals, npy headers that lie about
their shape). Whatever the input, a reader returns a Clip or raises its own MotionFileError
naming the file; it never runs code from a pickle and never allocates for a size the file
does not hold: every example runs under an address-space limit of 1 GB above what the
process already uses, so a blow-up shows as an error here rather than as a slow machine.

DANCELM_FUZZ_EXAMPLES sets the examples per test (default 150; derandomized, so CI runs the
same inputs every time). A failure is reported unshrunk (shrinking these inputs takes
minutes); DANCELM_FUZZ_SHRINK=1 shrinks it.
"""

import contextlib
import io
import os
import pickle
import resource
import struct
import sys
import types
import zipfile

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from dancelm_tools.motion_readers import MotionFileError, read_aist_pickle, read_amass_npz

EXAMPLES = int(os.environ.get("DANCELM_FUZZ_EXAMPLES", "150"))
PHASES = [Phase.explicit, Phase.generate] + (
    [Phase.shrink] if os.environ.get("DANCELM_FUZZ_SHRINK") else []
)
FUZZ = settings(
    max_examples=EXAMPLES,
    derandomize=True,
    deadline=None,
    database=None,
    phases=PHASES,
    suppress_health_check=[
        HealthCheck.too_slow,
        HealthCheck.data_too_large,
        HealthCheck.function_scoped_fixture,
    ],
)
HEADROOM = 1 << 30  # bytes of address space an example may add


# --- guards -------------------------------------------------------------------------------


def _address_space() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[0]) * resource.getpagesize()


@contextlib.contextmanager
def memory_limit(headroom=HEADROOM):
    """Lowers the address-space limit to what the process uses plus `headroom`: an
    allocation for a size a header claims but the file lacks fails instead of succeeding
    lazily."""
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    resource.setrlimit(resource.RLIMIT_AS, (_address_space() + headroom, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


# A module whose function records that it ran: pickles that name it must be refused
# before the call.
SENTINEL = types.ModuleType("dancelm_fuzz_sentinel")
SENTINEL.calls = []
SENTINEL.run = lambda *args: SENTINEL.calls.append(args)
sys.modules["dancelm_fuzz_sentinel"] = SENTINEL


def read_or_refuse(reader, path):
    """Runs the reader under the memory limit: a Clip, or its own error naming the file."""
    SENTINEL.calls.clear()
    try:
        with memory_limit():
            clip = reader(str(path))
    except MotionFileError as e:
        message = str(e)
        assert message.startswith(str(path)), message
        assert "MemoryError" not in message, (
            f"allocated for a size the file does not hold: {message}"
        )
        clip = None
    assert not SENTINEL.calls, "a pickle ran code"
    if clip is not None:
        assert clip.frames > 0 and np.all(np.isfinite(clip.rotations))
    return clip


# --- real-format inputs -------------------------------------------------------------------


def aist_dict(frames=6, seed=0):
    rng = np.random.default_rng(seed)
    return {
        "smpl_poses": rng.normal(scale=0.3, size=(frames, 72)),
        "smpl_trans": rng.normal(size=(frames, 3)).astype(np.float32),
        "smpl_scaling": np.array([95.0]),
    }


def aist_seeds(shared_dir):
    seeds = [pickle.dumps(aist_dict(), protocol=p) for p in (2, 4, 5)]
    seeds.append(pickle.dumps({k: v.tolist() for k, v in aist_dict(3).items()}, protocol=2))
    sample = shared_dir / "aist" / "sample.pkl" if shared_dir else None
    if sample is not None and sample.is_file():
        seeds.append(sample.read_bytes())
    return seeds


def amass_npz(frames=5, width=156, compressed=False, key="mocap_framerate"):
    rng = np.random.default_rng(frames)
    buffer = io.BytesIO()
    save = np.savez_compressed if compressed else np.savez
    save(
        buffer,
        poses=rng.normal(scale=0.3, size=(frames, width)),
        trans=rng.normal(size=(frames, 3)),
        betas=np.zeros(16),
        gender=np.array("female"),
        **{key: np.array(120.0)},
    )
    return buffer.getvalue()


def amass_seeds():
    return [
        amass_npz(),
        amass_npz(4, 72, compressed=True),
        amass_npz(3, 165, key="mocap_frame_rate"),
    ]


@pytest.fixture(scope="module")
def shared_dir():
    from conftest import SHARED_DATA

    return SHARED_DATA if (SHARED_DATA / "aist").is_dir() else None


# --- mutations ----------------------------------------------------------------------------

# Pickle fragments a mutation may splice in: calls of globals outside the allow-list (the
# sentinel, os.system, builtins.eval), allowed globals called with sizes they must not
# allocate, and length fields that claim more than follows.
PICKLE_SPLICES = [
    b"cdancelm_fuzz_sentinel\nrun\n(tR",
    b"\x8c\x15dancelm_fuzz_sentinel\x8c\x03run\x93)R",
    b"cos\nsystem\n(S'true'\ntR",
    b"cbuiltins\neval\n(S'1'\ntR",
    b"cnumpy\nndarray\n(J\x00\x00\x00\x40tR",
    b"cnumpy.core.multiarray\n_reconstruct\n(cnumpy\nndarray\n(J\x00\x00\x00\x40tS'b'\ntR",
    b"cnumpy\ndtype\n(S'O8'\nI0\nI1\ntR",
    b"B\xff\xff\xff\x7f",
    b"\x8e\x00\x00\x00\x00\x00\x00\x01\x00",
    b"X\xff\xff\xff\x0f",
    b"\x8a\x08\x00\x00\x00\x00\x00\x00\x00\x40",
    b"(I1\nI2\nl",
]


def mutate(data: bytes, draw) -> bytes:
    """A few random byte-level and splice mutations of `data`."""
    out = bytearray(data)
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(
            st.sampled_from(["flip", "set", "insert", "delete", "truncate", "duplicate", "splice"])
        )
        at = draw(st.integers(0, max(0, len(out) - 1)))
        if kind == "flip" and out:
            out[at] ^= 1 << draw(st.integers(0, 7))
        elif kind == "set" and out:
            out[at] = draw(st.sampled_from([0, 1, 0x7F, 0x80, 0xFF, ord("9"), ord("("), ord(".")]))
        elif kind == "insert":
            out[at:at] = draw(st.binary(min_size=1, max_size=8))
        elif kind == "delete":
            del out[at : at + draw(st.integers(1, 64))]
        elif kind == "truncate":
            del out[at:]
        elif kind == "duplicate":
            out[at:at] = out[at : at + draw(st.integers(1, 256))]
        elif kind == "splice":
            out[at:at] = draw(st.sampled_from(PICKLE_SPLICES))
    return bytes(out)


def lying_npy_header(shape) -> bytes:
    """An npy (version 1.0) header claiming `shape` of float64, padded as numpy pads it."""
    text = repr({"descr": "<f8", "fortran_order": False, "shape": tuple(shape)}).encode()
    text += b" " * (-(10 + len(text) + 1) % 64) + b"\n"
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(text)) + text


def npz_with(members: dict, compressed=False) -> bytes:
    buffer = io.BytesIO()
    method = zipfile.ZIP_DEFLATED if compressed else zipfile.ZIP_STORED
    with zipfile.ZipFile(buffer, "w", method) as z:
        for name, data in members.items():
            z.writestr(name, data)
    return buffer.getvalue()


def mutate_npz(data: bytes, draw) -> bytes:
    """Byte mutations, or an archive whose npy members carry mutated or lying headers."""
    if draw(st.booleans()):
        return mutate(data, draw)
    with zipfile.ZipFile(io.BytesIO(data)) as z:
        members = {name: z.read(name) for name in z.namelist()}
    name = draw(st.sampled_from(sorted(members)))
    if draw(st.booleans()):
        shape = draw(
            st.sampled_from([(10**12, 156), (1 << 24, 156), (1 << 40,), (5, 1 << 40), (-1, 72)])
        )
        members[name] = lying_npy_header(shape) + members[name][128:]
    else:
        members[name] = mutate(members[name], draw)
    return npz_with(members, compressed=draw(st.booleans()))


# --- the fuzz tests -----------------------------------------------------------------------


@FUZZ
@given(data=st.data())
def test_mutated_aist_pickles_read_or_are_refused(tmp_path, shared_dir, data):
    seeds = aist_seeds(shared_dir)
    seed = seeds[data.draw(st.integers(0, len(seeds) - 1))]
    path = tmp_path / "gBR_sBM_cAll_d04_mBR0_ch01.pkl"
    path.write_bytes(mutate(seed, data.draw))
    read_or_refuse(read_aist_pickle, path)


@FUZZ
@given(data=st.data())
def test_mutated_amass_archives_read_or_are_refused(tmp_path, data):
    seeds = amass_seeds()
    seed = seeds[data.draw(st.integers(0, len(seeds) - 1))]
    path = tmp_path / "clip_poses.npz"
    path.write_bytes(mutate_npz(seed, data.draw))
    read_or_refuse(read_amass_npz, path)


def test_the_seeds_themselves_read(tmp_path, shared_dir):
    for k, seed in enumerate(aist_seeds(shared_dir)):
        path = tmp_path / f"seed{k}.pkl"
        path.write_bytes(seed)
        assert read_or_refuse(read_aist_pickle, path) is not None
    for k, seed in enumerate(amass_seeds()):
        path = tmp_path / f"seed{k}.npz"
        path.write_bytes(seed)
        assert read_or_refuse(read_amass_npz, path) is not None


# --- lies the mutations may miss, each once -------------------------------------------------


def reconstruct(shape, dtype, data=None, protocol=2) -> bytes:
    """A pickled dict whose smpl_poses is an ndarray whose state claims `shape` of `dtype`
    over `data` (by default the 8 bytes of one element)."""
    array = np.zeros(1, dtype=dtype)

    class Lying:
        def __reduce__(self):
            fn, args, state = array.__reduce__()
            version, _, dt, fortran, raw = state
            return fn, args, (version, tuple(shape), dt, fortran, raw if data is None else data)

    return pickle.dumps({"smpl_poses": Lying(), "smpl_trans": np.zeros((1, 3))}, protocol=protocol)


LYING_PICKLES = {
    # ndarray called directly for 2^30 float64 (8 GB)
    "ndarray_call": b"\x80\x02}(X\n\x00\x00\x00smpl_posescnumpy\nndarray\nJ\x00\x00\x00@\x85R"
    b"X\n\x00\x00\x00smpl_transcnumpy\nndarray\nK\x01\x85Ru.",
    # _reconstruct asked for 2^30 elements up front
    "reconstruct_shape": b"\x80\x02}X\n\x00\x00\x00smpl_posescnumpy.core.multiarray\n_reconstruct\n"
    b"cnumpy\nndarray\nJ\x00\x00\x00@\x85C\x01b\x87Rs.",
    # an object array of 2^28 elements: numpy fills 2 GB with None before looking at the data
    "object_array": reconstruct((1 << 28,), "O", data=[0.0]),
    # a float array whose state claims 2^40 elements over 8 bytes of data
    "short_data": reconstruct((1 << 40,), "<f8"),
    # bytes whose length field claims 2^40 bytes
    "long_bytes": b"\x80\x04\x8e\x00\x00\x00\x00\x00\x01\x00\x00" + b"\x00" * 64,
}


def nested_reference_pickle(width=1 << 13) -> bytes:
    """A 40 KB pickle of a list of `width` references to one list of `width` floats:
    width^2 (67M) values, 512 MB as float64, if a reader converted it blindly."""
    row = [0.0] * width
    table = [row] * width
    return pickle.dumps({"smpl_poses": table, "smpl_trans": [[0.0, 0.0, 0.0]]}, protocol=2)


@pytest.mark.parametrize("name", sorted(LYING_PICKLES) + ["nested_references"])
def test_pickle_lying_about_sizes_is_refused_without_allocating(tmp_path, name):
    data = nested_reference_pickle() if name == "nested_references" else LYING_PICKLES[name]
    path = tmp_path / f"{name}.pkl"
    path.write_bytes(data)
    with pytest.raises(MotionFileError) as refused:
        with memory_limit(256 << 20):
            read_aist_pickle(str(path))
    assert str(refused.value).startswith(str(path))
    assert "MemoryError" not in str(refused.value), str(refused.value)


@pytest.mark.parametrize("shape", [(10**12, 156), (1 << 24, 156), (1 << 26, 72)])
@pytest.mark.parametrize("compressed", [False, True])
def test_npz_header_lying_about_its_shape_is_refused_without_allocating(
    tmp_path, shape, compressed
):
    members = {
        "poses.npy": lying_npy_header(shape) + b"\x00" * 64,
        "trans.npy": lying_npy_header((1, 3)) + b"\x00" * 24,
        "mocap_framerate.npy": lying_npy_header(()) + b"\x00" * 8,
    }
    path = tmp_path / "lying.npz"
    path.write_bytes(npz_with(members, compressed))
    with pytest.raises(MotionFileError, match=r"lying\.npz: field 'poses'"):
        with memory_limit(256 << 20):
            read_amass_npz(str(path))


def test_single_npy_with_a_lying_header_is_refused_without_allocating(tmp_path):
    path = tmp_path / "single.npz"
    path.write_bytes(lying_npy_header((10**12, 156)) + b"\x00" * 64)
    with pytest.raises(MotionFileError, match=r"single\.npz: .*npz"):
        with memory_limit(256 << 20):
            read_amass_npz(str(path))


@pytest.mark.parametrize("fragment", PICKLE_SPLICES[:4])
def test_pickle_calling_a_global_runs_nothing(tmp_path, fragment):
    SENTINEL.calls.clear()
    path = tmp_path / "call.pkl"
    path.write_bytes(b"\x80\x04" + fragment + b".")
    with pytest.raises(MotionFileError, match="refused to load pickle global"):
        read_aist_pickle(str(path))
    assert not SENTINEL.calls
