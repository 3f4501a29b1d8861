"""The tokenizer on real takes of the three CMU skeleton conventions, and the tokenize CLI."""

import json
import subprocess

import numpy as np
import pytest

import dancelm_native as dn

TAKES = ["60_01_scaled.bvh", "05_20_cgspeed-mb.bvh", "94_01_cgspeed-max.bvh"]


@pytest.mark.parametrize("take", TAKES)
def test_quantization_of_real_takes_stays_within_half_a_bin(shared_data, take):
    clip = dn.read_bvh(str(shared_data / "cmu" / take))
    tok = dn.Tokenizer(dn.fit_spec(dn.default_spec_json(), [clip], 0.1))
    report = tok.quantization_report(clip)
    assert report["frames"] > 100
    assert report["mean_abs_error_deg"] < 0.5, report["mean_abs_error_deg"]
    for joint, e in report["per_joint"].items():
        assert e["max_abs_in_range_error_deg"] <= e["half_bin_deg"] + 1e-9, (take, joint, e)
    # a real dance moves: the text form is not one repeated word
    words = tok.to_text(tok.encode(clip)).split()[5:]
    assert len(set(words)) > 0.9 * len(words)


def test_heading_channel_stays_small_while_the_dancer_turns(shared_data):
    # Salsa partners spin; the per-frame heading change must stay far from +-pi.
    clip = dn.read_bvh(str(shared_data / "cmu" / "61_01_scaled.bvh"))
    values = dn.Tokenizer().channel_values(clip)
    heading_delta = values[:, 0]
    total_turn = np.abs(np.sum(heading_delta))
    assert np.max(np.abs(heading_delta)) < 1.0
    assert np.sum(np.abs(heading_delta)) > 2 * np.pi, (
        "the take should contain at least one full turn"
    )
    assert np.isfinite(total_turn)


def run_cli(cli, *args):
    return subprocess.run([str(cli), *map(str, args)], capture_output=True, text=True, timeout=120)


def test_tokenize_cli_json_and_text(dancelm_cli, shared_data):
    take = shared_data / "cmu" / "60_01_scaled.bvh"
    out = run_cli(dancelm_cli, "tokenize", take, "--json")
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    for key in ("frames", "tokens", "mean_abs_error_deg", "max_abs_error_deg", "per_joint"):
        assert key in report
    assert report["tokens"] == 5 + report["frames"] * 44
    text = run_cli(
        dancelm_cli,
        "tokenize",
        take,
        "--text",
        "--bins",
        "128",
        "--joints",
        "pelvis,left_hip,right_hip,left_knee,right_knee",
    )
    assert text.returncode == 0, text.stderr
    words = text.stdout.split()
    assert words[:5] == ["<bos>", "<dancer:none>", "<genre:none>", "<music:none>", "<source:none>"]
    assert len(words) - 5 == report["frames"]
    assert all(len(w) == 4 + 5 * 3 for w in words[5:])


def test_tokenize_cli_spec_option_reproduces_the_python_tokens(dancelm_cli, shared_data, tmp_path):
    take = shared_data / "cmu" / "94_01_cgspeed-max.bvh"
    clip = dn.read_bvh(str(take))
    spec = dn.fit_spec(dn.default_spec_json(), [clip], 1.0)
    (tmp_path / "spec.json").write_text(spec)
    out = run_cli(dancelm_cli, "tokenize", take, "--text", "--spec", tmp_path / "spec.json")
    assert out.returncode == 0, out.stderr
    tok = dn.Tokenizer(spec)
    assert np.array_equal(tok.from_text(out.stdout.rstrip("\n")), tok.encode(clip))


@pytest.mark.parametrize(
    "args,needle",
    [
        (["missing.bvh"], "missing.bvh"),
        (["{bad}", "--bins", "100000"], "bins must be"),
        (["{bad}", "--joints", "pelvis,elbow"], "unknown SMPL joint 'elbow'"),
        (["{bad}", "--frobnicate"], "unknown option --frobnicate"),
        ([], "expected FILE.bvh"),
    ],
)
def test_tokenize_cli_errors_are_one_line_with_exit_code_2(
    dancelm_cli, fixtures_dir, tmp_path, args, needle
):
    good = fixtures_dir / "crlf_tabs_scientific.bvh"  # any existing file: options are checked first
    args = [str(good) if a == "{bad}" else a for a in args]
    out = run_cli(
        dancelm_cli, "tokenize", *[str(tmp_path / a) if a == "missing.bvh" else a for a in args]
    )
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], out.stderr


def test_every_subcommand_has_help(dancelm_cli):
    overview = run_cli(dancelm_cli, "--help")
    assert overview.returncode == 0
    names = [
        line.split()[0]
        for line in overview.stdout.split("commands:")[1].splitlines()
        if line.startswith("  ") and line.strip()
    ]
    assert "tokenize" in names and "convert" in names
    for name in names:
        out = run_cli(dancelm_cli, name, "--help")
        assert out.returncode == 0 and "usage: dancelm " + name in out.stdout, name
