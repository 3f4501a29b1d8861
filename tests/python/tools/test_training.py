"""Training: a tiny run lowers validation bits/frame, the exported file scores the same in
the native module as in PyTorch, resume continues the same run, evaluation runs."""

import json
import subprocess
import sys

import numpy as np
import pytest
import torch
from corpus_fixtures import write_aist_folder
from train import parse_args

import dancelm_native as dn
from dancelm_tools.corpus import Corpus
from dancelm_tools.model import GPT, config_for
from dancelm_tools.model_file import read_metadata, read_model_file
from dancelm_tools.motion_readers import read_aist_pickle
from dancelm_tools.prepare import prepare_corpus
from dancelm_tools.scoring import sliding_token_bits
from dancelm_tools.training import train, validate

TINY = [
    "--config",
    "tiny",
    "--batch",
    "8",
    "--lr",
    "5e-3",
    "--dropout",
    "0.0",
    "--warmup-fraction",
    "0.1",
    "--threads",
    "2",
    "--no-progress",
]


def score_both_ways(path, corpus_dir):
    """The exported file loaded natively and in PyTorch, and the native score of one fixture
    take: (native model, torch model, tokenizer, its token sequence, the native report)."""
    native = dn.Model.load(str(path))
    model, _ = read_model_file(str(path))
    clip = read_aist_pickle(corpus_dir.parent / "aist" / "gPO_sBM_cAll_d10_mPO1_ch08.pkl")
    cond = {"dancer": "d10", "genre": "pop"}
    tok = native.tokenizer
    return native, model, tok, tok.encode(clip, cond).astype(np.int64), native.score(clip, cond)


@pytest.fixture(scope="module")
def corpus_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("train")
    aist = write_aist_folder(root / "aist", seconds=8.0)
    # 32 bins: a small vocabulary that a tiny model learns within a short test.
    prepare_corpus(
        str(root / "corpus"), aist=[str(aist)], bins=32, progress=False, log=lambda s: None
    )
    return root / "corpus"


@pytest.fixture(scope="module")
def trained(corpus_dir, tmp_path_factory):
    run = tmp_path_factory.mktemp("run")
    args = parse_args(
        [
            "--corpus",
            str(corpus_dir),
            "--out",
            str(run),
            "--steps",
            "300",
            "--val-every",
            "100",
            "--ckpt-every",
            "100",
            "--max-minutes",
            "1.9",
            "--export",
            str(run / "tiny.safetensors"),
            *TINY,
        ]
    )
    result = train(args)
    return run, result


def test_tiny_training_lowers_validation_bits(trained, corpus_dir):
    run, result = trained
    corpus = Corpus(str(corpus_dir))
    torch.manual_seed(0)
    fresh = GPT(config_for("tiny", corpus.tokenizer.vocab_size))
    before = validate(fresh, corpus, corpus.split("val"), True, "cpu", None, sliding=True)
    after = result["val_bits_per_frame"]
    # Under two minutes (--max-minutes 1.9 bounds it), and clearly learned: on 2 free
    # cores 300 steps take about 25 s and reach about a third of the untrained model's
    # bits; on a machine busy enough to cut the run short, it still gets below 85%.
    assert result["elapsed_s"] < 120
    assert after < 0.85 * before, (before, after)
    # The log, metrics and plot are there.
    assert "validation" in (run / "train.log").read_text()
    rows = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
    assert any("val_bpf" in r for r in rows) and any("train_bpf" in r for r in rows)
    assert (run / "train.png").read_bytes()[:4] == b"\x89PNG"


def test_export_has_provenance_and_tokenizer(trained, corpus_dir):
    run, result = trained
    meta = read_metadata(str(run / "tiny.safetensors"))
    prov = meta["provenance"]
    assert prov["steps"] == result["steps"] and prov["config"] == "tiny"
    assert prov["bits_per_frame"] == pytest.approx(result["val_bits_per_frame"])
    assert prov["data"]["frames"]["train"] > 0 and prov["wall_time_s"] > 0
    # The corpus is AIST++-style: the file carries the credit its CC BY 4.0 licence asks for.
    assert len(prov["data_credits"]) == 1 and "CC BY 4.0" in prov["data_credits"][0]
    assert meta["tokenizer_spec"] == json.loads((corpus_dir / "tokenizer.json").read_text())


def test_native_score_matches_pytorch(trained, corpus_dir):
    run, _ = trained
    path = str(run / "tiny.safetensors")
    native, model, tok, seq, report = score_both_ways(path, corpus_dir)
    bits = sliding_token_bits(model, seq, tok.prefix_length, tok.tokens_per_frame)
    assert report["window_slides"] > 0  # the comparison covers sliding windows too
    torch_bpf = bits.sum() / report["frames"]
    assert torch_bpf == pytest.approx(report["bits_per_frame"], rel=0.005)
    np.testing.assert_allclose(bits, report["token_bits"], atol=1e-3)


def test_resume_continues_the_same_run(corpus_dir, tmp_path):
    common = [
        "--corpus",
        str(corpus_dir),
        "--steps",
        "12",
        "--val-every",
        "6",
        "--ckpt-every",
        "6",
        "--log-every",
        "2",
        *TINY,
    ]
    train(parse_args([*common, "--out", str(tmp_path / "straight")]))
    train(parse_args([*common, "--out", str(tmp_path / "split"), "--stop-after", "6"]))
    half = torch.load(tmp_path / "split" / "checkpoint.pt", weights_only=False)
    assert half["step"] == 6
    train(parse_args([*common, "--out", str(tmp_path / "split"), "--resume"]))
    a = torch.load(tmp_path / "straight" / "checkpoint.pt", weights_only=False)
    b = torch.load(tmp_path / "split" / "checkpoint.pt", weights_only=False)
    assert a["step"] == b["step"] == 12
    for name, t in a["model"].items():
        torch.testing.assert_close(b["model"][name], t, atol=1e-6, rtol=0)
    tr_a = [h["train_bpf"] for h in a["history"] if "train_bpf" in h]
    tr_b = [h["train_bpf"] for h in b["history"] if "train_bpf" in h]
    np.testing.assert_allclose(tr_a, tr_b, rtol=1e-6)


def test_train_on_missing_corpus_is_a_clear_error(tmp_path, repo_root, build_dir):
    r = subprocess.run(
        [
            sys.executable,
            str(repo_root / "scripts" / "train.py"),
            "--corpus",
            str(tmp_path / "nothing"),
            "--out",
            str(tmp_path / "run"),
            "--steps",
            "1",
        ],
        capture_output=True,
        text=True,
        env={"PYTHONPATH": f"{build_dir}:{repo_root / 'scripts'}"},
    )
    assert r.returncode == 2
    assert "index.json: cannot read the corpus index" in r.stderr
    assert "Traceback" not in r.stderr


def test_evaluate_reports_baselines_and_generation(
    trained, corpus_dir, repo_root, build_dir, tmp_path
):
    run, _ = trained
    prefix = tmp_path / "ev"
    r = subprocess.run(
        [
            sys.executable,
            str(repo_root / "scripts" / "evaluate.py"),
            str(run / "tiny.safetensors"),
            str(corpus_dir),
            "--split",
            "val",
            "--json",
            "--out",
            str(prefix),
            "--gen-seconds",
            "4",
            "--gen-variations",
            "1",
            "--long-seconds",
            "3",
            "--window-seconds",
            "2",
            "--threads",
            "1",
        ],
        capture_output=True,
        text=True,
        env={"PYTHONPATH": f"{build_dir}:{repo_root / 'scripts'}"},
    )
    assert r.returncode == 0, r.stderr
    result = json.loads(r.stdout)
    b = result["baselines"]
    tok = dn.Tokenizer((corpus_dir / "tokenizer.json").read_text())
    assert b["uniform"]["bits_per_frame"] == pytest.approx(tok.channels * np.log2(tok.bins))
    assert b["marginal"]["bits_per_frame"] < b["uniform"]["bits_per_frame"]
    assert b["previous_frame"]["bits_per_frame"] < b["marginal"]["bits_per_frame"]
    assert set(result["model_conditioned"]["per_joint_bits_per_frame"]) == {"root", *tok.joints}
    assert result["quantization"]["mean_abs_error_deg"] < 0.5
    g = result["generation"]
    assert g["long"]["seconds"] == 3 and len(g["long"]["thirds"]) == 3
    assert set(g["per_genre"]) == {"break", "pop"}
    assert 0.0 <= g["genre_separability"]["accuracy_on_generated"] <= 1.0
    assert (tmp_path / "ev.png").read_bytes()[:4] == b"\x89PNG"


def test_evaluate_refuses_a_model_of_another_tokenizer(corpus_dir, repo_root, build_dir, tmp_path):
    from dancelm_tools.random_model import make_model

    make_model("tiny", 0, str(tmp_path / "default.safetensors"))  # the default, unfitted spec
    r = subprocess.run(
        [
            sys.executable,
            str(repo_root / "scripts" / "evaluate.py"),
            str(tmp_path / "default.safetensors"),
            str(corpus_dir),
            "--no-generate",
        ],
        capture_output=True,
        text=True,
        env={"PYTHONPATH": f"{build_dir}:{repo_root / 'scripts'}"},
    )
    assert r.returncode == 2
    assert "tokenizer spec differs from the corpus" in r.stderr


# ----------------------------------------------------------------------------- frame model

FRAME_TINY = [
    "--config",
    "frame-tiny",
    "--batch",
    "8",
    "--lr",
    "3e-3",
    "--dropout",
    "0.0",
    "--warmup-fraction",
    "0.1",
    "--threads",
    "2",
    "--no-progress",
]


@pytest.fixture(scope="module")
def trained_frame(corpus_dir, tmp_path_factory):
    run = tmp_path_factory.mktemp("frame-run")
    labels = run / "labels.json"
    labels.write_text(json.dumps({"genre": {"pop": {"label": "Pop", "description": "AIST++ pop"}}}))
    args = parse_args(
        [
            "--corpus",
            str(corpus_dir),
            "--out",
            str(run),
            "--steps",
            "120",
            "--val-every",
            "60",
            "--ckpt-every",
            "60",
            "--max-minutes",
            "1.5",
            "--export",
            str(run / "frame.safetensors"),
            "--export-dtype",
            "float16",
            "--conditioning-labels",
            str(labels),
            *FRAME_TINY,
        ]
    )
    return run, train(args)


def test_frame_training_starts_at_the_linear_fit_and_improves_on_it(trained_frame, corpus_dir):
    from dancelm_tools.frame_model import FrameLM, fit_linear_paths, frame_config_for

    run, result = trained_frame
    corpus = Corpus(str(corpus_dir))
    tok = corpus.tokenizer
    cfg = frame_config_for("frame-tiny", tok.vocab_size, tok.channels, tok.bins, tok.prefix_length)
    torch.manual_seed(0)
    previous_value = FrameLM(cfg)  # location = the previous frame's value
    fitted = FrameLM(cfg)
    fit_linear_paths(fitted, [corpus.frame_bins(c) for c in corpus.split("train")])
    val = corpus.split("val")
    b_prev = validate(previous_value, corpus, val, True, "cpu", None, sliding=True)
    b_fit = validate(fitted, corpus, val, True, "cpu", None, sliding=True)
    assert b_fit < b_prev  # the ridge fit is a better start than "the previous value"
    assert result["val_bits_per_frame"] < b_fit, (b_prev, b_fit, result["val_bits_per_frame"])
    assert "linear location path fitted" in (run / "train.log").read_text()


def test_exported_frame_model_scores_the_same_natively(trained_frame, corpus_dir):
    from dancelm_tools.frame_training import frame_sliding_bits

    run, result = trained_frame
    path = str(run / "frame.safetensors")
    meta = read_metadata(path)
    assert meta["model_config"]["architecture"] == "frame"
    assert meta["provenance"]["architecture"] == "frame"
    native, model, tok, seq, report = score_both_ways(path, corpus_dir)
    assert native.info()["conditioning_labels"]["genre"]["pop"]["label"] == "Pop"
    bits = frame_sliding_bits(model, seq, tok.prefix_length, tok.channels)
    assert report["window_slides"] > 0
    got = np.asarray(report["token_bits"]).reshape(report["frames"], -1)[:, :-1]
    np.testing.assert_allclose(got, bits, atol=1e-3)


def test_frame_resume_continues_the_same_run(corpus_dir, tmp_path):
    common = [
        "--corpus",
        str(corpus_dir),
        "--steps",
        "8",
        "--val-every",
        "4",
        "--ckpt-every",
        "4",
        "--log-every",
        "2",
        *FRAME_TINY,
    ]
    train(parse_args([*common, "--out", str(tmp_path / "straight")]))
    train(parse_args([*common, "--out", str(tmp_path / "split"), "--stop-after", "4"]))
    train(parse_args([*common, "--out", str(tmp_path / "split"), "--resume"]))
    a = torch.load(tmp_path / "straight" / "checkpoint.pt", weights_only=False)
    b = torch.load(tmp_path / "split" / "checkpoint.pt", weights_only=False)
    assert a["step"] == b["step"] == 8
    for name, t in a["model"].items():
        torch.testing.assert_close(b["model"][name], t, atol=1e-6, rtol=0)


def test_a_bad_labels_file_fails_before_training(corpus_dir, tmp_path, repo_root, build_dir):
    labels = tmp_path / "labels.json"
    labels.write_text(json.dumps({"genre": {"tango": {"label": "Tango"}}}))
    r = subprocess.run(
        [
            sys.executable,
            str(repo_root / "scripts" / "train.py"),
            "--corpus",
            str(corpus_dir),
            "--out",
            str(tmp_path / "run"),
            "--steps",
            "5",
            "--conditioning-labels",
            str(labels),
            *FRAME_TINY,
        ],
        capture_output=True,
        text=True,
        env={"PYTHONPATH": f"{build_dir}:{repo_root / 'scripts'}"},
    )
    assert r.returncode == 2
    assert f"{labels}: conditioning_labels.genre.tango: 'tango' is not a genre value" in r.stderr
    assert not (tmp_path / "run" / "checkpoint.pt").exists()


def test_balanced_weights_share_windows_equally_among_genres():
    from dancelm_tools.training import balanced_weights

    clips = [
        {"frames": 900, "conditions": {"genre": "salsa"}},
        {"frames": 100, "conditions": {"genre": "salsa"}},
        {"frames": 50, "conditions": {"genre": "walk"}},
    ]
    w = balanced_weights(clips, "genre")
    assert w.sum() == pytest.approx(1.0)
    assert w[0] + w[1] == pytest.approx(0.5) and w[2] == pytest.approx(0.5)
    assert w[0] == pytest.approx(9 * w[1])  # within a genre, in proportion to frames


def test_init_from_starts_at_the_trained_weights(trained_frame, corpus_dir, tmp_path):
    from dancelm_tools.frame_model import FrameLM, frame_config_for
    from dancelm_tools.training import init_weights

    run, _ = trained_frame
    tok = Corpus(str(corpus_dir)).tokenizer
    cfg = frame_config_for("frame-tiny", tok.vocab_size, tok.channels, tok.bins, tok.prefix_length)
    saved = torch.load(run / "checkpoint.pt", map_location="cpu", weights_only=False)["model"]
    for source in (run / "checkpoint.pt", run / "frame.safetensors"):
        model = FrameLM(cfg)
        init_weights(model, str(source))
        for name, t in model.state_dict().items():
            # The model file stores float16: equal to its rounding.
            want = saved[name].half().float() if source.suffix == ".safetensors" else saved[name]
            assert torch.equal(t, want), (source, name)
    other = FrameLM(
        frame_config_for(
            "frame-tiny", tok.vocab_size, tok.channels, tok.bins, tok.prefix_length, n_embd=32
        )
    )
    with pytest.raises(
        ValueError, match="--init-from .*checkpoint.pt: not a model of this configuration"
    ):
        init_weights(other, str(run / "checkpoint.pt"))
