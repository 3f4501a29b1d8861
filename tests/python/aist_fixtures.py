"""Self-made AIST++-style takes (AMASS npz layout: Z up, 30 fps) for the manifest, beat and
corpus tests: a dancer whose limbs swing to a stop on every beat of a known grid (the joints'
speed dips exactly there), and one that moves without any beat. write_tiny_aistpp() lays
tests/fixtures/aistpp_tiny_manifest.tsv and its npz files out in a temporary folder."""

import pathlib
import shutil

import numpy as np

import dancelm_native as dn

FIXTURE_MANIFEST = (
    pathlib.Path(__file__).resolve().parents[1] / "fixtures" / "aistpp_tiny_manifest.tsv"
)
# The first beat (seconds) of each self-made take; None: a take without beats.
FIRST_BEAT_S = {"synth_a": 0.2, "synth_b": 0.37, "synth_c": 0.1, "synth_d": None}
SWINGING = (
    "left_shoulder",
    "right_shoulder",
    "left_elbow",
    "right_elbow",
    "left_hip",
    "right_hip",
    "left_knee",
    "right_knee",
    "spine1",
)


def _amplitudes(rng) -> np.ndarray:
    amp = np.zeros((24, 3))
    for name in SWINGING:
        amp[dn.smpl_joint_names().index(name)] = rng.uniform(0.3, 0.7, 3) * rng.choice([-1, 1], 3)
    return amp


def beat_stroke(t: np.ndarray, bpm: float, first_beat_s: float) -> np.ndarray:
    """0 -> 1 over one beat, back to 0 over the next, with zero speed on every beat:
    w - sin(2 pi w) / (2 pi) of the beat fraction w, reversed on odd beats."""
    u = (t - first_beat_s) * bpm / 60.0
    w = u % 1.0
    s = w - np.sin(2 * np.pi * w) / (2 * np.pi)
    return np.where(np.floor(u) % 2 == 0, s, 1.0 - s)


def beat_take(frames: int, fps: float, bpm: float, first_beat_s: float, seed: int = 0):
    """(poses (T, 72), trans (T, 3)) of limbs that stop on every beat, plus 2 mm of noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(frames) / fps
    poses = _amplitudes(rng)[None] * beat_stroke(t, bpm, first_beat_s)[:, None, None]
    poses = poses + rng.normal(0, 0.002, poses.shape)
    trans = np.zeros((frames, 3))
    trans[:, 2] = 0.9  # Z up: the pelvis 0.9 m above the floor
    return poses.reshape(frames, 72), trans


def beatless_take(frames: int, fps: float, seed: int = 0):
    """Smooth random motion (low-passed noise) with no beat grid."""
    rng = np.random.default_rng(seed)
    noise = rng.normal(0, 1, (frames + 60, 24, 3))
    kernel = np.exp(-0.5 * (np.arange(-30, 31) / 6.0) ** 2)
    smooth = np.apply_along_axis(lambda x: np.convolve(x, kernel / kernel.sum(), "valid"), 0, noise)
    poses = smooth[:frames] * (np.abs(_amplitudes(rng)) * 4)[None]
    trans = np.zeros((frames, 3))
    trans[:, 2] = 0.9
    return poses.reshape(frames, 72), trans


def write_npz(path, poses, trans, fps: float = 30.0) -> None:
    np.savez(
        path,
        poses=poses.astype(np.float32),
        trans=trans.astype(np.float32),
        mocap_framerate=np.float64(fps),
        gender=np.array("neutral"),
        betas=np.zeros(10, np.float32),
    )


def write_tiny_aistpp(folder: pathlib.Path) -> pathlib.Path:
    """The fixture manifest and its takes under `folder`; returns the manifest's path."""
    import csv

    manifest = folder / "aistpp_manifest.tsv"
    shutil.copy(FIXTURE_MANIFEST, manifest)
    (folder / "aistpp").mkdir(exist_ok=True)
    with open(manifest, encoding="utf-8", newline="") as f:
        rows = list(csv.DictReader(f, delimiter="\t"))
    for k, row in enumerate(rows):
        stem = row["file"][: -len(".npz")]
        frames, fps, bpm = int(row["frames"]), float(row["fps"]), float(row["bpm"])
        first = FIRST_BEAT_S[stem]
        if first is None:
            poses, trans = beatless_take(frames, fps, seed=k)
        else:
            poses, trans = beat_take(frames, fps, bpm, first, seed=k)
        write_npz(folder / "aistpp" / row["file"], poses, trans, fps)
    return manifest
