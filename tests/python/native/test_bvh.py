"""The BVH bindings (read_bvh, write_bvh, bvh_info, bvh_conventions) and `dancelm convert`."""

import subprocess

import numpy as np
import pytest

import dancelm_native as dn


def rotation_matrices(axis_angle):
    """(..., 3) axis-angle -> (..., 3, 3), Rodrigues, to compare rotations whatever the sign."""
    angle = np.linalg.norm(axis_angle, axis=-1, keepdims=True)
    axis = np.where(angle > 1e-12, axis_angle / np.maximum(angle, 1e-12), 0.0)
    x, y, z = axis[..., 0], axis[..., 1], axis[..., 2]
    zero = np.zeros_like(x)
    k = np.stack([zero, -z, y, z, zero, -x, -y, x, zero], axis=-1).reshape(axis.shape[:-1] + (3, 3))
    a = angle[..., None]
    return np.eye(3) + np.sin(a) * k + (1 - np.cos(a)) * (k @ k)


@pytest.mark.parametrize(
    "take,convention,fps",
    [
        ("60_01_scaled.bvh", "daz43", 120.005),
        ("05_20_cgspeed-mb.bvh", "cgspeed_mb31", 120.0),
        ("94_01_cgspeed-max.bvh", "cgspeed_max31", 120.0),
    ],
)
def test_real_take_reads_writes_and_reads_back(shared_data, tmp_path, take, convention, fps):
    path = str(shared_data / "cmu" / take)
    info = dn.bvh_info(path)
    assert info["convention"] == convention
    assert info["fps"] == pytest.approx(fps, abs=0.01)
    assert len(info["mapped_smpl_joints"]) >= 21 and "pelvis" in info["mapped_smpl_joints"]
    assert info["joint_map"]["pelvis"] in info["joints"]

    clip = dn.read_bvh(path)
    assert clip.frames == info["frames"] > 500
    assert clip.fps == pytest.approx(fps, abs=0.01)
    # metres: a standing pelvis is roughly a metre above the floor, never 30 or 0.3
    assert 0.6 < float(np.median(clip.trans[:, 1])) < 1.2
    assert np.isfinite(clip.rotations).all()

    out = str(tmp_path / "written.bvh")
    dn.write_bvh(clip, out)
    written = dn.bvh_info(out)
    assert written["convention"] == "smpl" and written["unit_scale"] == 1.0
    assert written["joints"][:3] == ["pelvis", "left_hip", "left_knee"]
    back = dn.read_bvh(out)
    assert back.frames == clip.frames
    assert np.abs(back.trans - clip.trans).max() < 1e-5
    assert (
        np.abs(rotation_matrices(back.rotations) - rotation_matrices(clip.rotations)).max() < 1e-5
    )


def test_fps_and_convention_overrides(shared_data):
    path = str(shared_data / "cmu" / "60_02_scaled.bvh")
    as_written = dn.read_bvh(path)
    at_60 = dn.read_bvh(path, fps=60)
    assert at_60.fps == 60.0 and at_60.frames == as_written.frames  # reinterpreted, not resampled
    assert np.array_equal(dn.read_bvh(path, convention="daz43").rotations, as_written.rotations)
    with pytest.raises(ValueError, match="lacks"):
        dn.read_bvh(path, convention="cgspeed_mb31")
    with pytest.raises(ValueError, match="unknown BVH convention 'nope'"):
        dn.read_bvh(path, convention="nope")
    with pytest.raises(ValueError, match="fps must be positive"):
        dn.read_bvh(path, fps=0)
    assert set(dn.bvh_conventions()) == {
        "cgspeed_mb31",
        "cgspeed_max31",
        "cmu_asf31",
        "daz43",
        "smpl",
    }


def asf_named_bvh(knee_bend_deg: float) -> str:
    """A self-made BVH with the joint names of CMU's ASF files (offsets in CMU units, rounded
    from a typical subject), two frames: at rest, then the left knee bent."""

    def joint(name, offset, children="", end=None):
        tail = f"End Site {{ OFFSET {end} }}" if end else ""
        return (
            f"JOINT {name} {{ OFFSET {offset} CHANNELS 3 Zrotation Yrotation Xrotation "
            f"{children} {tail} }}"
        )

    def leg(s, x):
        return joint(
            f"{s}hipjoint",
            "0 0 0",
            joint(
                f"{s}femur",
                f"{1.6 * x} -1.8 0.7",
                joint(
                    f"{s}tibia",
                    f"{2.4 * x} -6.6 0",
                    joint(
                        f"{s}foot",
                        f"{2.6 * x} -7.3 0",
                        joint(f"{s}toes", f"{0.2 * x} -0.6 2.1", end="0 0 1.1"),
                    ),
                ),
            ),
        )

    def arm(s, x):
        return joint(
            f"{s}clavicle",
            "0 0 0",
            joint(
                f"{s}humerus",
                f"{3.2 * x} 0.8 -0.6",
                joint(
                    f"{s}radius",
                    f"{5.2 * x} 0 0",
                    joint(
                        f"{s}wrist",
                        f"{3.7 * x} 0 0",
                        joint(
                            f"{s}hand",
                            "0 0 0",
                            joint(f"{s}fingers", f"{0.5 * x} 0 0", end=f"{0.4 * x} 0 0"),
                        )
                        + joint(f"{s}thumb", "0 0 0", end=f"{0.4 * x} 0 0.4"),
                    ),
                ),
            ),
        )

    spine = joint(
        "lowerback",
        "0 0 0",
        joint(
            "upperback",
            "0 2.1 -0.2",
            joint(
                "thorax",
                "0 2.1 0",
                joint(
                    "lowerneck",
                    "0 0 0",
                    joint("upperneck", "0 1.6 0.2", joint("head", "0 1.7 -0.2", end="0 1.7 0")),
                )
                + arm("l", 1)
                + arm("r", -1),
            ),
        ),
    )
    text = (
        "HIERARCHY\nROOT hip { OFFSET 0 0 0 CHANNELS 6 Xposition Yposition Zposition "
        "Zrotation Yrotation "
        f"Xrotation {leg('l', 1)} {leg('r', -1)} {spine} }}\n"
    )
    channels = 6 + 3 * 30
    rest = ["0", "17", "0"] + ["0"] * (channels - 3)
    bent = list(rest)
    bent[6 + 3 * 2 + 2] = str(
        knee_bend_deg
    )  # ltibia's Xrotation (joints: hip, lhipjoint, lfemur, ltibia)
    return text.replace("{", "\n{\n").replace("}", "\n}\n") + (
        f"MOTION\nFrames: 2\nFrame Time: 0.0333333\n{' '.join(rest)}\n{' '.join(bent)}\n"
    )


def test_cmu_asf_names_are_detected_on_a_self_made_file(tmp_path):
    path = tmp_path / "asf_named.bvh"
    path.write_text(asf_named_bvh(60.0))
    info = dn.bvh_info(str(path))
    assert info["convention"] == "cmu_asf31" and len(info["joints"]) == 31
    assert info["unit"] == "CMU units (1/0.45 inch)"
    assert info["joint_map"]["left_knee"] == "ltibia" and info["joint_map"]["spine3"] == "lowerneck"
    clip = dn.read_bvh(str(path))
    assert clip.fps == pytest.approx(30.0, abs=1e-3)
    positions = clip.joint_positions()
    names = dn.smpl_joint_names()
    hip, knee, ankle = (names.index(n) for n in ("left_hip", "left_knee", "left_ankle"))
    # metres: the leg measures about SMPL's, and the bent knee puts the ankle behind the knee.
    leg = np.linalg.norm(positions[0, knee] - positions[0, hip]) + np.linalg.norm(
        positions[0, ankle] - positions[0, knee]
    )
    assert 0.7 < leg < 0.95
    shin_rest, shin_bent = (positions[t, ankle] - positions[t, knee] for t in (0, 1))
    angle = np.degrees(
        np.arccos(shin_rest @ shin_bent / np.linalg.norm(shin_rest) / np.linalg.norm(shin_bent))
    )
    # The file's own shin (2.6, -7.3, 0) turned 60 degrees about X swings by this angle:
    shin = np.array([2.6, -7.3, 0.0])
    turned = np.asarray(dn.euler_to_matrix(np.radians([0.0, 0.0, 60.0]), "ZYX")) @ shin
    expected = np.degrees(np.arccos(shin @ turned / (shin @ shin)))
    assert angle == pytest.approx(expected, abs=0.5) and expected > 50
    assert shin_bent[2] < 0  # behind: +Z is forward


def test_cmu_asf_named_take(shared_data):
    info = dn.bvh_info(str(shared_data / "cmu_general" / "16_01.bvh"))
    assert info["convention"] == "cmu_asf31" and info["fps"] == pytest.approx(30.0, abs=0.01)
    assert len(info["mapped_smpl_joints"]) == 24
    clip = dn.read_bvh(str(shared_data / "cmu_general" / "16_01.bvh"))
    assert 0.6 < float(np.median(clip.trans[:, 1])) < 1.2


def test_errors_name_the_file(fixtures_dir, tmp_path):
    truncated = str(fixtures_dir / "truncated_frame.bvh")
    with pytest.raises(
        ValueError, match=r"truncated_frame\.bvh:21: expected 9 values in frame 2, found 5"
    ):
        dn.read_bvh(truncated)
    with pytest.raises(ValueError, match=r"truncated_hierarchy\.bvh:\d+: expected OFFSET value 3"):
        dn.bvh_info(str(fixtures_dir / "truncated_hierarchy.bvh"))
    unknown = str(fixtures_dir / "crlf_tabs_scientific.bvh")
    with pytest.raises(
        ValueError,
        match=r"crlf_tabs_scientific\.bvh: unknown BVH skeleton \(joints found: Hips, Chest, Leg\)",
    ):
        dn.read_bvh(unknown)
    missing = str(tmp_path / "missing.bvh")
    with pytest.raises(ValueError, match="missing.bvh: cannot open"):
        dn.read_bvh(missing)
    bad = dn.Clip(30.0, np.zeros((2, 3)), np.zeros((2, 24, 3)))
    with pytest.raises(ValueError, match="nowhere"):
        dn.write_bvh(bad, str(tmp_path / "nowhere" / "out.bvh"))


def test_convert_cli(dancelm_cli, shared_data, tmp_path, fixtures_dir):
    out = tmp_path / "salsa_smpl.bvh"
    run = subprocess.run(
        [
            str(dancelm_cli),
            "convert",
            str(shared_data / "cmu" / "60_10_scaled.bvh"),
            str(out),
            "--fps",
            "30",
        ],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr
    assert "daz43" in run.stdout
    info = dn.bvh_info(str(out))
    assert info["convention"] == "smpl" and info["fps"] == pytest.approx(30.0)
    source = dn.bvh_info(str(shared_data / "cmu" / "60_10_scaled.bvh"))
    assert abs(info["frames"] - source["frames"] * 30.0 / source["fps"]) <= 1.5
    assert not list(tmp_path.glob("*.part*"))  # the temporary name is gone

    help_text = subprocess.run(
        [str(dancelm_cli), "convert", "--help"], capture_output=True, text=True
    )
    assert (
        help_text.returncode == 0
        and "--fps N" in help_text.stdout
        and "--source-fps" in help_text.stdout
    )

    bad = subprocess.run(
        [str(dancelm_cli), "convert", str(fixtures_dir / "truncated_frame.bvh"), str(out)],
        capture_output=True,
        text=True,
    )
    assert bad.returncode == 2
    assert len(bad.stderr.strip().splitlines()) == 1 and "truncated_frame.bvh:21" in bad.stderr
