"""The model subcommands of the CLI: info, generate, score and their flags, for both
architectures."""

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
from frame_model_testing import write_spread_frame_model
from model_testing import spec_json, write_spread_model

import dancelm_native as dn


@pytest.fixture(scope="module", params=["tiny", "frame-tiny"])
def model_path(request, tmp_path_factory):
    path = tmp_path_factory.mktemp("cli") / f"{request.param}.safetensors"
    write = write_spread_frame_model if request.param.startswith("frame") else write_spread_model
    write(path, request.param, 5, spec_json({"dancer": ["alice"], "genre": ["salsa"]}))
    return path


def run(cli, *args, ok=True):
    p = subprocess.run([str(cli), *map(str, args)], capture_output=True, text=True, timeout=120)
    if ok:
        assert p.returncode == 0, p.stderr
    return p


def test_info_text_and_json(dancelm_cli, model_path):
    text = run(dancelm_cli, "info", model_path).stdout
    assert "parameters" in text and "alice" in text and "window" in text
    info = json.loads(run(dancelm_cli, "info", model_path, "--json").stdout)
    assert info["parameters"] == dn.Model.load(str(model_path)).parameters
    assert info["vocabulary"]["conditioning"]["genre"] == ["none", "salsa"]


def test_generate_variations_prompt_control_and_score(dancelm_cli, model_path, tmp_path):
    take = tmp_path / "take.bvh"
    p = run(dancelm_cli, "generate", model_path, "--frames", 40, "--out", take, "--seed", 1)
    assert "40/40" in p.stderr  # the progress bar
    prompt = tmp_path / "prompt.bvh"
    dn.write_bvh(dn.read_bvh(str(take)).slice(0, 10), str(prompt))

    out = tmp_path / "out.bvh"
    run(
        dancelm_cli,
        "generate",
        model_path,
        "--frames",
        30,
        "--out",
        out,
        "--prompt",
        prompt,
        "--control",
        "left_knee,right_knee",
        "--control-from",
        take,
        "--dancer",
        "alice",
        "--genre",
        "salsa",
        "--seed",
        3,
        "--variations",
        2,
        "--temperature",
        0.8,
        "--top-k",
        40,
        "--top-p",
        0.9,
        "--quiet",
    )
    # The add-on's naming of variation files: out.bvh, out.v2.bvh.
    a, b = (dn.read_bvh(str(tmp_path / name)) for name in ("out.bvh", "out.v2.bvh"))
    assert a.frames == b.frames == 30
    tok = dn.Model.load(str(model_path)).tokenizer
    knees = tok.joint_channels("left_knee") + tok.joint_channels("right_knee")
    keys = tok.encode_frames(dn.read_bvh(str(take))).reshape(40, -1)[10:40, knees]
    for clip in (a, b):
        assert np.array_equal(tok.encode_frames(clip).reshape(30, -1)[:, knees], keys)
    assert not np.array_equal(a.rotations, b.rotations)

    report = json.loads(run(dancelm_cli, "score", model_path, take, "--json").stdout)
    assert report["frames"] == 40 and report["bits_per_frame"] > 0
    assert set(report["per_joint_bits_per_frame"]) == {"root", *tok.joints}
    text = run(dancelm_cli, "score", model_path, take, "--dancer", "alice").stdout
    assert "bits/frame" in text and "left_knee" in text


def test_bad_input_exits_2_with_one_line(dancelm_cli, model_path, tmp_path):
    cases = [
        (
            [
                "generate",
                model_path,
                "--frames",
                5,
                "--out",
                tmp_path / "x.bvh",
                "--genre",
                "polka",
            ],
            "salsa",
        ),
        (
            [
                "generate",
                model_path,
                "--frames",
                5,
                "--out",
                tmp_path / "x.bvh",
                "--control",
                "neck",
            ],
            "--control-from",
        ),
        (["generate", model_path, "--out", tmp_path / "x.bvh"], "--frames"),
        (["info", tmp_path / "missing.safetensors"], "missing.safetensors"),
        (["score", model_path, tmp_path / "missing.bvh"], "missing.bvh"),
    ]
    for args, word in cases:
        p = run(dancelm_cli, *args, ok=False)
        assert p.returncode == 2, (args, p.stderr)
        assert word in p.stderr and p.stderr.count("\n") == 1, p.stderr


def test_score_with_controlled_joints_first(dancelm_cli, model_path, tmp_path):
    take = tmp_path / "take.bvh"
    run(dancelm_cli, "generate", model_path, "--frames", 20, "--out", take, "--seed", 2, "--quiet")
    p = run(
        dancelm_cli, "score", model_path, take, "--first", "left_elbow,root", "--json", ok=False
    )
    if dn.Model.load(str(model_path)).architecture == "frame":
        assert p.returncode == 0, p.stderr
        first = json.loads(p.stdout)
        plain = json.loads(run(dancelm_cli, "score", model_path, take, "--json").stdout)
        assert first["frames"] == plain["frames"] == 20
        assert first["bits_per_frame"] != plain["bits_per_frame"]
        assert "frame-level model" in run(dancelm_cli, "info", model_path).stdout
    else:  # the flat model always predicts in the canonical order
        assert p.returncode == 2 and "frame-level model" in p.stderr


def test_generate_underscore_names_keep_the_old_variation_files(dancelm_cli, model_path, tmp_path):
    """--underscore-names writes OUT_1.bvh ... OUT_V.bvh, the CLI's naming before the add-on's
    (OUT.bvh, OUT.v2.bvh, ...) became the one naming; the same seed gives the same motion."""
    run(
        dancelm_cli,
        "generate",
        model_path,
        "--frames",
        8,
        "--out",
        tmp_path / "new.bvh",
        "--seed",
        2,
        "--variations",
        3,
        "--quiet",
    )
    run(
        dancelm_cli,
        "generate",
        model_path,
        "--frames",
        8,
        "--out",
        tmp_path / "old.bvh",
        "--seed",
        2,
        "--variations",
        3,
        "--underscore-names",
        "--quiet",
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "new.bvh",
        "new.v2.bvh",
        "new.v3.bvh",
        "old_1.bvh",
        "old_2.bvh",
        "old_3.bvh",
    ]
    # The CLI's C++ naming and the add-on's (core/variation_files, which the scripts use) agree.
    from dancelm.core.variation_files import variation_paths

    assert [p.name for p in map(Path, variation_paths(str(tmp_path / "new.bvh"), 3))] == [
        "new.bvh",
        "new.v2.bvh",
        "new.v3.bvh",
    ]
    for new, old in (("new.bvh", "old_1.bvh"), ("new.v3.bvh", "old_3.bvh")):
        assert np.array_equal(
            dn.read_bvh(str(tmp_path / new)).rotations, dn.read_bvh(str(tmp_path / old)).rotations
        )
