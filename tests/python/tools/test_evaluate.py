"""scripts/evaluate.py end to end on a self-made corpus with an untrained tiny flat GPT and a
tiny frame-level model: the model's bits/frame, the controlled-first measurement, the
linear baselines, the plausibility cases, genre steering, the summary and the plot; bad
options are clear errors."""

import json
import subprocess
import sys

import numpy as np
import pytest
from corpus_fixtures import write_aist_folder
from frame_model_testing import write_spread_frame_model

import dancelm_native as dn
from dancelm_tools.controlled_first import controlled_mask
from dancelm_tools.corpus import Corpus
from dancelm_tools.frame_model import controlled_first_order
from dancelm_tools.frame_training import frame_sliding_bits
from dancelm_tools.model_file import read_model_file
from dancelm_tools.plausibility import ARM_JOINTS
from dancelm_tools.prepare import prepare_corpus
from dancelm_tools.random_model import make_model

FAST = [
    "--threads",
    "1",
    "--gen-seconds",
    "4",
    "--gen-variations",
    "1",
    "--long-seconds",
    "3",
    "--window-seconds",
    "2",
    "--plausibility-frames",
    "30",
    "--plausibility-seeds",
    "3",
]


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    root = tmp_path_factory.mktemp("evaluate")
    aist = write_aist_folder(root / "aist", seconds=8.0)
    prepare_corpus(
        str(root / "corpus"), aist=[str(aist)], bins=32, progress=False, log=lambda s: None
    )
    model = root / "tiny.safetensors"
    make_model("tiny", 0, str(model), (root / "corpus" / "tokenizer.json").read_text())
    return root, model


@pytest.fixture(scope="module")
def frame_file(setup):
    """A frame-tiny model on the corpus's tokenizer with weights spread out (far from a
    fresh initialisation's zero network outputs), as the parity tests make them."""
    root, _ = setup
    path = root / "frame.safetensors"
    write_spread_frame_model(
        path, "frame-tiny", 3, (root / "corpus" / "tokenizer.json").read_text()
    )
    return path


def run(repo_root, build_dir, *args):
    return subprocess.run(
        [sys.executable, str(repo_root / "scripts" / "evaluate.py"), *args],
        capture_output=True,
        text=True,
        env={"PYTHONPATH": f"{build_dir}:{repo_root / 'scripts'}"},
    )


def test_evaluate_reports_linear_baseline_plausibility_and_steering(setup, repo_root, build_dir):
    root, model = setup
    prefix = root / "ev"
    r = run(repo_root, build_dir, str(model), str(root / "corpus"), "--out", str(prefix), *FAST)
    assert r.returncode == 0, r.stderr
    result = json.loads((root / "ev.json").read_text())
    b = result["baselines"]
    # Sines are linear in their past: the linear baseline is the best one.
    assert b["linear"]["bits_per_frame"] < b["previous_frame"]["bits_per_frame"]
    assert result["best_baseline"]["name"].startswith("linear")
    assert set(b["linear"]["per_joint_bits_per_frame"]) == set(
        b["previous_frame"]["per_joint_bits_per_frame"]
    )
    assert b["linear"]["separator_bits_per_frame"] == 0.0
    assert "linear_same_genre" in b  # two genres: each val clip under its genre's fit

    p = result["plausibility"]
    demo = p["cases"]["demo_arms"]
    assert demo["controlled"] == ["left_shoulder", "right_shoulder", "left_elbow", "right_elbow"]
    assert demo["prompt_frames"] == 60 and demo["frames"] == 30
    assert [s["variation"] for s in demo["per_seed"]] == [0, 1, 2]
    assert demo["conditions"] == {"genre": "break"}  # the first genre, as demo.sh picks
    real = p["cases"]["real_prompt"]["prompts"]
    assert len(real) == 2 and {c["conditions"]["genre"] for c in real.values()} == {"break", "pop"}
    for case in [demo, *real.values()]:
        for s in case["per_seed"]:
            assert 0.0 <= s["floating_fraction"] <= 1.0
            assert 0.0 <= s["knee_flexion_median_deg"] <= 180.0
    d = p["data"]
    assert d["floating_fraction"] == 0.0  # the fixture never leaves the floor
    assert sum(d["knee_flexion_histogram"]["fraction"]) == pytest.approx(1.0)
    assert len(p["long"]["thirds"]) == 3

    gs = result["generation"]["genre_separability"]
    assert gs["values"] == ["break", "pop"] and gs["chance"] == 0.5
    assert 0.0 <= gs["accuracy_on_generated"] <= 1.0
    assert gs["accuracy_on_real_split"] == 1.0  # the classifier itself separates real windows
    assert set(result["timings_s"]) >= {"model_scoring", "baselines", "generation", "plausibility"}
    assert "plausibility" in r.stdout and "genre steering" in r.stdout
    assert (root / "ev.png").read_bytes()[:4] == b"\x89PNG"

    # A flat GPT: the free channels' bits in the canonical order only, from the same scoring.
    assert result["architecture"] == "gpt"
    cf = result["controlled_first"]
    assert cf["joints"] == ARM_JOINTS and cf["controlled_channels"] == 12
    assert cf["controlled_first"] is None and "canonical order only" in cf["reason"]
    can = cf["canonical"]
    assert can["bits_per_frame"] == pytest.approx(result["model_conditioned"]["bits_per_frame"])
    assert can["controlled_bits_per_frame"] == pytest.approx(
        sum(result["model_conditioned"]["per_joint_bits_per_frame"][j] for j in ARM_JOINTS)
    )
    assert "controlled-first n/a" in r.stdout


def test_evaluate_a_frame_model(setup, frame_file, repo_root, build_dir):
    root, _ = setup
    r = run(
        repo_root,
        build_dir,
        str(frame_file),
        str(root / "corpus"),
        "--out",
        str(root / "frame_ev"),
        *FAST,
    )
    assert r.returncode == 0, r.stderr
    result = json.loads((root / "frame_ev.json").read_text())
    assert result["architecture"] == "frame"
    mc = result["model_conditioned"]
    assert mc["separator_bits_per_frame"] == 0.0  # separators are implied
    assert mc["bits_per_frame"] != result["model_unconditioned"]["bits_per_frame"]

    # Controlled-first: the canonical order is the model's own figure, each order's parts
    # add up, the arms-first figure is the model's with that channel order, and that order
    # is the native scorer's for first_joints (on a decoded clip and its own tokens).
    cf = result["controlled_first"]
    assert cf["frames"] == result["frames"]
    can, first = cf["canonical"], cf["controlled_first"]
    assert can["bits_per_frame"] == pytest.approx(mc["bits_per_frame"])
    for part in (can, first):
        assert part["controlled_bits_per_frame"] + part["uncontrolled_bits_per_frame"] == (
            pytest.approx(part["bits_per_frame"])
        )
    corpus = Corpus(str(root / "corpus"))
    tok = corpus.tokenizer
    mask = controlled_mask(tok, ARM_JOINTS)
    order = controlled_first_order(tok.channels, list(np.flatnonzero(mask)))
    model, _ = read_model_file(str(frame_file))
    free = sum(
        frame_sliding_bits(model, corpus.sequence(c), tok.prefix_length, tok.channels, order=order)[
            :, ~mask
        ].sum()
        for c in corpus.split("val")
    )
    assert first["uncontrolled_bits_per_frame"] == pytest.approx(free / result["frames"], rel=1e-3)
    assert abs(cf["uncontrolled_gain_bits_per_frame"]) > 1e-3  # the orders do differ
    native = dn.Model.load(str(frame_file))
    clip = corpus.split("val")[0]
    motion = tok.decode(corpus.sequence(clip))
    seq = np.asarray(tok.encode(motion, clip["conditions"]), dtype=np.int64)
    for joints, o in (([], None), (ARM_JOINTS, order)):
        got = native.score(motion, clip["conditions"], first_joints=joints)["token_bits"]
        want = frame_sliding_bits(model, seq, tok.prefix_length, tok.channels, order=o)
        np.testing.assert_allclose(np.reshape(got, (len(want), -1))[:, :-1], want, atol=1e-3)
    assert cf["uncontrolled_gain_bits_per_frame"] == pytest.approx(
        can["uncontrolled_bits_per_frame"] - first["uncontrolled_bits_per_frame"]
    )
    assert "with them first" in r.stdout

    # Every other part runs on the frame model's file.
    assert (
        result["baselines"]["linear"]["bits_per_frame"]
        < (result["baselines"]["previous_frame"]["bits_per_frame"])
    )
    assert len(result["generation"]["long"]["thirds"]) == 3
    assert result["generation"]["genre_separability"]["values"] == ["break", "pop"]
    demo = result["plausibility"]["cases"]["demo_arms"]
    assert [s["variation"] for s in demo["per_seed"]] == [0, 1, 2]
    assert len(result["plausibility"]["cases"]["real_prompt"]["prompts"]) == 2
    assert (root / "frame_ev.png").read_bytes()[:4] == b"\x89PNG"


def test_steering_values_on_the_command_line(setup, repo_root, build_dir):
    root, model = setup
    # A prompt longer than every clip of the split: plausibility is skipped with the reason.
    r = run(
        repo_root,
        build_dir,
        str(model),
        str(root / "corpus"),
        "--out",
        str(root / "one"),
        "--steer-values",
        "pop",
        *FAST,
        "--prompt-seconds",
        "20",
    )
    assert r.returncode == 0, r.stderr
    result = json.loads((root / "one.json").read_text())
    assert set(result["generation"]["per_genre"]) == {"pop"}
    assert "skipped" in result["generation"]["genre_separability"]
    assert "longer than the prompt" in result["plausibility"]["skipped"]
    assert "plausibility: skipped" in r.stdout
    r = run(
        repo_root,
        build_dir,
        str(model),
        str(root / "corpus"),
        "--out",
        str(root / "two"),
        "--no-plausibility",
        *FAST,
    )
    assert r.returncode == 0, r.stderr
    assert "plausibility" not in json.loads((root / "two.json").read_text())


def test_default_steering_values_have_a_train_window(setup):
    from argparse import Namespace

    from dancelm_tools.evaluation import steering_values

    root, _ = setup
    corpus = Corpus(str(root / "corpus"))
    clip_s = min(c["frames"] for c in corpus.split("train")) / corpus.tokenizer.fps
    args = Namespace(steer_group="genre", steer_values=None, window_seconds=clip_s)
    assert steering_values(corpus.tokenizer, corpus, args) == ("genre", ["break", "pop"])
    args.window_seconds = (
        1.5 * max(c["frames"] for c in corpus.split("train")) / (corpus.tokenizer.fps)
    )
    assert steering_values(corpus.tokenizer, corpus, args) == ("genre", [])
    args.steer_values = "pop"  # chosen on the command line: tested as asked
    assert steering_values(corpus.tokenizer, corpus, args) == ("genre", ["pop"])


def test_an_unknown_steering_value_is_a_clear_error(setup, repo_root, build_dir):
    root, model = setup
    r = run(repo_root, build_dir, str(model), str(root / "corpus"), "--steer-values", "break,XX")
    assert r.returncode == 2
    assert "--steer-values: XX not among the model's genre values (break, pop)" in r.stderr
    assert "Traceback" not in r.stderr
    r = run(repo_root, build_dir, str(model), str(root / "corpus"), "--steer-group", "mood")
    assert r.returncode == 2 and "--steer-group mood: not a conditioning group" in r.stderr
    r = run(repo_root, build_dir, str(model), str(root / "corpus"), "--demo-genre", "tango")
    assert r.returncode == 2
    assert "--demo-genre tango: not among the model's genres (none, break, pop)" in r.stderr
    r = run(
        repo_root,
        build_dir,
        str(model),
        str(root / "corpus"),
        "--first-joints",
        "left_elbow,left_wing",
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "--first-joints: left_wing not among the model's joints (" in r.stderr


def test_evaluate_at_two_guidance_scales_with_beats_groups_and_fid(setup, repo_root, build_dir):
    """A frame model with conditions on every frame, beat inputs and a recommended guidance
    of 2: generation, steering, plausibility, FID_k and the beat runs at guidance 1 and 2;
    bits/frame by group add up to the model's."""
    from frame_model_testing import spread_frame_model

    from dancelm_tools.model_file import write_model_file

    root, _ = setup
    tok_json = (root / "corpus" / "tokenizer.json").read_text()
    path = root / "beats.safetensors"
    model = spread_frame_model("frame-tiny", 5, tok_json, frame_conditions=True, beat_inputs=True)
    write_model_file(
        str(path), model, tok_json, {"kind": "test"}, sampling_defaults={"guidance": 2.0}
    )
    beat_opts = ["--beat-tempi", "90,120", "--beat-seconds", "3", "--beat-seeds", "2"]
    r = run(
        repo_root,
        build_dir,
        str(path),
        str(root / "corpus"),
        "--out",
        str(root / "beats_ev"),
        *FAST,
        *beat_opts,
        "--fid-seconds",
        "1",
    )
    assert r.returncode == 0, r.stderr
    result = json.loads((root / "beats_ev.json").read_text())
    assert result["guidance"] == {"values": [1.0, 2.0], "default": 2.0, "shown": 2.0}
    assert set(result["by_guidance"]) == {"1", "2"}
    for g, e in result["by_guidance"].items():
        assert e["generation"]["guidance"] == float(g)
        assert e["generation"]["genre_separability"]["values"] == ["break", "pop"]
        assert e["fid"]["fid_k"] >= 0.0 and e["fid"]["diversity"] > 0.0
        assert e["plausibility"]["guidance"] == float(g)
        assert set(e["plausibility"]["per_genre"]) == {"break", "pop"}
        b = e["beats"]
        assert b["guidance"] == float(g) and len(b["runs"]) == 4  # 2 tempi x 2 variations
        for run_ in b["runs"]:
            assert 0.0 <= run_["bas"] <= 1.0 and 0.0 <= run_["no_beat_bas"] <= 1.0
    assert result["beats"]["guidance"] == 2.0 and result["beats"]["sigma_s"] == 0.05
    assert result["scored_with_beats"] is True
    assert "guidance 1:" in r.stdout and "guidance 2:" in r.stdout and "BAS" in r.stdout

    # By genre, the model's and the baselines' bits add up to their figures on the split.
    groups = result["bits_by_group"]["groups"]
    genres = {k: v for k, v in groups.items() if k.startswith("genre:")}
    assert set(genres) == {"genre:break", "genre:pop"}
    assert sum(v["frames"] for v in genres.values()) == result["frames"]
    for name, whole in (
        ("model", result["model_conditioned"]),
        ("linear", result["baselines"]["linear"]),
    ):
        total = sum(v[name]["all"] * v["frames"] for v in genres.values()) / result["frames"]
        assert total == pytest.approx(whole["bits_per_frame"], rel=1e-6)
        for v in genres.values():
            assert v[name]["joints"] + v[name]["root"] == pytest.approx(v[name]["all"])

    # Bad guidance is a clear error before any work.
    r = run(repo_root, build_dir, str(path), str(root / "corpus"), "--guidance", "1,x")
    assert r.returncode == 2 and "--guidance 1,x: expected numbers" in r.stderr
