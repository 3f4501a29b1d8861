"""Self-made motion files for the data-preparation and training tests: AIST++-style
pickles and AMASS-style npz files of smooth, learnable motion (sines whose frequency
depends on the genre), written into a temporary folder."""

import pickle

import numpy as np

AIST_TRAIN = [
    "gBR_sBM_cAll_d04_mBR1_ch01",
    "gBR_sBM_cAll_d05_mBR2_ch02",
    "gBR_sFM_cAll_d06_mBR3_ch03",
    "gPO_sBM_cAll_d10_mPO2_ch03",
    "gPO_sBM_cAll_d11_mPO3_ch04",
    "gPO_sFM_cAll_d12_mPO4_ch05",
]
AIST_VAL = ["gBR_sBM_cAll_d04_mBR0_ch07", "gPO_sBM_cAll_d10_mPO1_ch08"]
AIST_IGNORED = "gBR_sFM_cAll_d05_mBR5_ch14"
GENRE_HZ = {"BR": 1.0, "PO": 2.0}


def smooth_motion(frames: int, fps: float, hz: float, seed: int):
    """(trans (T,3), poses (T,72)): every joint swings sinusoidally, the root walks. The
    swing's shape depends only on `hz` (one dance per genre); `seed` picks where in the
    dance a clip starts, so held-out clips are new stretches of the same dance."""
    shape = np.random.default_rng(int(hz * 1000))
    phase = shape.uniform(0, 2 * np.pi, size=(1, 72))
    amp = shape.uniform(0.1, 0.4, size=(1, 72))
    start = np.random.default_rng(seed).uniform(0, 10)
    t = start + np.arange(frames)[:, None] / fps
    poses = amp * np.sin(2 * np.pi * hz * t + phase)
    trans = np.concatenate(
        [0.3 * np.sin(0.5 * t), 0.9 + 0.05 * np.sin(2 * np.pi * hz * t), 0.2 * t], axis=1
    )
    return trans, poses


def write_aist_folder(root, seconds: float = 8.0, fps: float = 60.0):
    """AIST++-style motions with official-style split files; returns the folder."""
    root.mkdir(parents=True, exist_ok=True)
    names = AIST_TRAIN + AIST_VAL + [AIST_IGNORED]
    for i, name in enumerate(names):
        genre = name[1:3]
        trans, poses = smooth_motion(int(seconds * fps), fps, GENRE_HZ[genre], seed=i)
        data = {
            "smpl_poses": poses,
            "smpl_trans": (trans * 100.0).astype(np.float32),
            "smpl_scaling": np.array([100.0]),
        }
        with open(root / f"{name}.pkl", "wb") as f:
            pickle.dump(data, f)
    (root / "crossmodal_train.txt").write_text("\n".join(AIST_TRAIN + [AIST_IGNORED]) + "\n")
    (root / "crossmodal_test.txt").write_text("\n".join(AIST_VAL) + "\n")
    (root / "ignore_list.txt").write_text(AIST_IGNORED + "\n")
    return root


def write_amass_folder(root, seconds: float = 3.0, fps: float = 120.0):
    """AMASS-style npz files in HuMoR sub-datasets, plus a shape.npz and a too-short clip."""
    files = {
        "CMU/01/01_01_poses.npz": seconds,
        "SFU/0005/0005_Walking001_poses.npz": seconds,
        "HumanEva/S1/Box_1_poses.npz": seconds,
        "KIT/3/short_poses.npz": 0.5,
    }
    for i, (rel, secs) in enumerate(files.items()):
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        trans, poses = smooth_motion(int(secs * fps), fps, 1.5, seed=100 + i)
        full = np.zeros((len(poses), 156))
        full[:, :66] = poses[:, :66]
        trans_zup = np.stack([trans[:, 0], -trans[:, 2], trans[:, 1]], axis=1)
        np.savez(
            path,
            poses=full,
            trans=trans_zup,
            betas=np.zeros(16),
            gender=np.array("neutral"),
            mocap_framerate=np.array(fps),
        )
    np.savez(root / "CMU" / "01" / "shape.npz", betas=np.zeros(16), gender=np.array("male"))
    return root
