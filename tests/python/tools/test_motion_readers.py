"""AIST++ pickle and AMASS npz readers: fields, units, frames, and refusal of bad files."""

import os
import pickle

import numpy as np
import pytest

import dancelm_native as dn
from dancelm_tools.motion_readers import (
    AIST_FPS,
    MotionFileError,
    parse_aist_name,
    read_aist_pickle,
    read_amass_npz,
)


def write_aist(path, frames=20, scaling=None, seed=0, **overrides):
    rng = np.random.default_rng(seed)
    data = {
        "smpl_poses": rng.normal(scale=0.3, size=(frames, 72)),
        "smpl_trans": rng.normal(size=(frames, 3)).astype(np.float32),
    }
    if scaling is not None:
        data["smpl_scaling"] = np.array([scaling])
    data.update(overrides)
    with open(path, "wb") as f:
        pickle.dump(data, f, protocol=4)
    return data


def test_aist_fixture_reads_with_scaling(tmp_path):
    path = tmp_path / "gBR_sBM_cAll_d04_mBR0_ch01.pkl"
    data = write_aist(path, scaling=95.0)
    clip = read_aist_pickle(path)
    assert clip.fps == AIST_FPS and clip.frames == 20
    np.testing.assert_allclose(clip.trans, data["smpl_trans"].astype(np.float64) / 95.0)
    np.testing.assert_allclose(clip.rotations, data["smpl_poses"].reshape(20, 24, 3))


def test_aist_protocol2_and_plain_lists_read(tmp_path):
    path = tmp_path / "p2.pkl"
    data = {
        "smpl_poses": np.zeros((3, 72)).tolist(),
        "smpl_trans": [[0.0, 1.0, 2.0]] * 3,
        "smpl_scaling": 2.0,
        "note": "strings are fine",
    }
    with open(path, "wb") as f:
        pickle.dump(data, f, protocol=2)
    clip = read_aist_pickle(path)
    np.testing.assert_allclose(clip.trans[0], [0.0, 0.5, 1.0])


def test_aist_sample_from_shared_data(shared_data):
    path = shared_data / "aist" / "sample.pkl"
    if not path.exists():
        pytest.skip(f"{path} not found")
    clip = read_aist_pickle(path)
    with open(path, "rb") as f:
        raw = pickle.load(f)  # the trusted reference: the file is known here
    assert clip.frames == 127 and clip.fps == 60.0
    np.testing.assert_allclose(clip.rotations.reshape(127, 72), raw["smpl_poses"])
    np.testing.assert_allclose(clip.trans, raw["smpl_trans"].astype(np.float64))
    # And the native tokenizer accepts it.
    ids = dn.Tokenizer().encode(clip, {})
    assert len(ids) > 0


class RunsCode:
    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def test_malicious_pickle_is_refused_and_runs_nothing(tmp_path):
    marker = tmp_path / "pwned"
    path = tmp_path / "evil.pkl"
    with open(path, "wb") as f:
        pickle.dump({"smpl_poses": RunsCode(marker), "smpl_trans": np.zeros((1, 3))}, f)
    with pytest.raises(MotionFileError, match=r"evil\.pkl.*refused.*(posix|os)\.system"):
        read_aist_pickle(path)
    assert not marker.exists()


def test_pickle_with_eval_global_is_refused(tmp_path):
    path = tmp_path / "eval.pkl"
    # GLOBAL builtins eval, then call it: what a hand-made exploit looks like.
    path.write_bytes(b"cbuiltins\neval\n(S'1+1'\ntR.")
    with pytest.raises(MotionFileError, match="builtins.eval"):
        read_aist_pickle(path)


def test_corrupt_pickle_names_the_file(tmp_path):
    path = tmp_path / "broken.pkl"
    good = tmp_path / "good.pkl"
    write_aist(good)
    path.write_bytes(good.read_bytes()[:200])
    with pytest.raises(MotionFileError, match=r"broken\.pkl: not a readable pickle"):
        read_aist_pickle(path)


@pytest.mark.parametrize(
    "overrides,needle",
    [
        ({"smpl_poses": np.zeros((5, 70))}, r"'smpl_poses' must have shape \(N, 72\)"),
        ({"smpl_trans": np.zeros((4, 3))}, "'smpl_trans' has 4 frames but 'smpl_poses' has 5"),
        ({"smpl_poses": np.full((5, 72), np.nan)}, "'smpl_poses' has a NaN"),
        ({"smpl_scaling": np.array([0.0])}, "'smpl_scaling' must be one positive number"),
    ],
)
def test_aist_bad_fields_are_named(tmp_path, overrides, needle):
    path = tmp_path / "bad.pkl"
    write_aist(path, frames=5, **overrides)
    with pytest.raises(MotionFileError, match=needle):
        read_aist_pickle(path)


def test_aist_missing_field(tmp_path):
    path = tmp_path / "nopose.pkl"
    with open(path, "wb") as f:
        pickle.dump({"smpl_trans": np.zeros((2, 3))}, f)
    with pytest.raises(MotionFileError, match=r"nopose\.pkl: missing field 'smpl_poses'"):
        read_aist_pickle(path)


def test_aist_names_parse():
    assert parse_aist_name("motions/gBR_sBM_cAll_d04_mBR0_ch01.pkl") == {
        "dancer": "d04",
        "genre": "BR",
        "music": "mBR0",
    }
    assert parse_aist_name("gJB_sFM_c01_d09_mJB5_ch10") == {
        "dancer": "d09",
        "genre": "JB",
        "music": "mJB5",
    }
    assert parse_aist_name("sample.pkl") is None


def write_amass(path, frames=12, width=156, fps_key="mocap_framerate", fps=120.0, seed=0, drop=()):
    rng = np.random.default_rng(seed)
    fields = {
        "poses": rng.normal(scale=0.3, size=(frames, width)),
        "trans": rng.normal(size=(frames, 3)),
        "betas": np.zeros(16),
        "gender": np.array("neutral"),
        fps_key: np.array(fps),
    }
    for k in drop:
        fields.pop(k)
    np.savez(path, **fields)
    return fields


@pytest.mark.parametrize("fps_key", ["mocap_framerate", "mocap_frame_rate"])
def test_amass_reads_either_fps_key_and_turns_z_up_into_y_up(tmp_path, fps_key):
    path = tmp_path / "take_poses.npz"
    f = write_amass(path, fps_key=fps_key, fps=100.0)
    clip = read_amass_npz(path)
    assert clip.fps == 100.0 and clip.frames == 12
    # Z up -> Y up: (x, y, z) -> (x, z, -y).
    t = f["trans"]
    np.testing.assert_allclose(clip.trans, np.stack([t[:, 0], t[:, 2], -t[:, 1]], axis=1))
    # Body joints copied, SMPL-H finger columns not taken as SMPL hands.
    np.testing.assert_allclose(clip.rotations[:, 1:22].reshape(12, -1), f["poses"][:, 3:66])
    assert np.all(clip.rotations[:, 22:] == 0)
    # The root's world orientation is rotated by the same change of frame.
    r_file = np.asarray(dn.axis_angle_to_matrix(f["poses"][3, :3]))
    r_clip = np.asarray(dn.axis_angle_to_matrix(clip.rotations[3, 0]))
    change = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]], dtype=float)
    np.testing.assert_allclose(r_clip, change @ r_file, atol=1e-9)


def test_amass_smpl_72_keeps_hands(tmp_path):
    path = tmp_path / "smpl.npz"
    f = write_amass(path, width=72)
    clip = read_amass_npz(path)
    np.testing.assert_allclose(clip.rotations[:, 22:].reshape(12, -1), f["poses"][:, 66:72])


def test_amass_without_poses_is_a_clear_error(tmp_path):
    path = tmp_path / "noposes.npz"
    write_amass(path, drop=("poses",))
    with pytest.raises(MotionFileError, match=r"noposes\.npz: missing field 'poses'"):
        read_amass_npz(path)


def test_amass_without_fps_is_a_clear_error(tmp_path):
    path = tmp_path / "nofps.npz"
    write_amass(path, drop=("mocap_framerate",))
    with pytest.raises(MotionFileError, match="mocap_framerate' or 'mocap_frame_rate"):
        read_amass_npz(path)


def test_amass_object_array_is_refused_without_unpickling(tmp_path):
    path = tmp_path / "objects.npz"
    np.savez(
        path,
        poses=np.array([{"a": 1}], dtype=object),
        trans=np.zeros((1, 3)),
        mocap_framerate=np.array(30.0),
    )
    with pytest.raises(MotionFileError, match=r"objects\.npz"):
        read_amass_npz(path)


def test_amass_not_an_npz(tmp_path):
    path = tmp_path / "junk.npz"
    path.write_bytes(b"this is not a zip file")
    with pytest.raises(MotionFileError, match=r"junk\.npz: not a readable npz"):
        read_amass_npz(path)
