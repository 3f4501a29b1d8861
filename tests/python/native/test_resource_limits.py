"""Resource limits through the CLI, under a 1 GB address-space limit: a real BVH of 10^7
frames and model headers that claim 10^12 parameters (or every field at its largest) are
refused with one clear line naming the file and the limit, exit code 2, before anything
large is allocated (the limit would turn such an allocation into a crash)."""

import json
import resource
import struct
import subprocess

import pytest

import dancelm_native as dn

ADDRESS_SPACE = 1 << 30


def limited():
    resource.setrlimit(resource.RLIMIT_AS, (ADDRESS_SPACE, ADDRESS_SPACE))


def run_cli(cli, *args):
    return subprocess.run(
        [cli, *map(str, args)], capture_output=True, text=True, preexec_fn=limited, timeout=300
    )


def test_bvh_with_ten_million_frames_is_refused(tmp_path, dancelm_cli):
    # A whole file, not a lying header: one joint with one channel, 10^7 frame lines (20 MB).
    path = tmp_path / "ten_million.bvh"
    with open(path, "w") as f:
        f.write(
            "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n}\n"
            "MOTION\nFrames: 10000000\nFrame Time: 0.0083333\n"
        )
        f.write("0\n" * 10_000_000)
    run = run_cli(dancelm_cli, "tokenize", path, "--text")
    assert run.returncode == 2, run.stderr
    assert run.stderr.strip().count("\n") == 0, run.stderr
    assert (
        f"{path}:8: 'Frames: 10000000' is more than the 1000000 frames dancelm reads" in run.stderr
    )


def header_only_model(path, **config_overrides):
    """A model file with valid metadata whose model_config claims `config_overrides` and
    4 KB of data: what a downloaded file that lies about its size looks like."""
    spec = dn.default_spec_json()
    config = {
        "vocab_size": dn.Tokenizer(spec).vocab_size,
        "block_size": 1024,
        "n_layer": 1,
        "n_head": 16,
        "n_embd": 1024,
        **config_overrides,
    }
    metadata = {
        "format": "dancelm-model",
        "format_version": "1",
        "tokenizer": spec,
        "model_config": json.dumps(config),
        "conditioning": json.dumps(json.loads(spec)["conditions"]),
        "provenance": "{}",
    }
    header = json.dumps({"__metadata__": metadata}).encode()
    path.write_bytes(struct.pack("<Q", len(header)) + header + bytes(4096))
    return path


def parameters(vocab, block, layers, width):
    return vocab * width + block * width + layers * (12 * width * width + 13 * width) + 2 * width


VOCAB = dn.Tokenizer(dn.default_spec_json()).vocab_size


@pytest.mark.parametrize(
    "config, claimed",
    [
        ({"n_layer": 80000, "n_embd": 1024}, parameters(VOCAB, 1024, 80000, 1024)),  # 1.0e12
        (
            {"n_layer": 1 << 24, "n_embd": 1 << 24},
            2**63 - 1,
        ),  # every field at its largest: saturated
    ],
)
def test_model_header_claiming_a_trillion_parameters_is_refused(
    tmp_path, dancelm_cli, config, claimed
):
    assert claimed > 10**12
    path = header_only_model(tmp_path / "claims.safetensors", **config)
    run = run_cli(dancelm_cli, "info", path)
    assert run.returncode == 2, run.stderr
    assert run.stderr.strip().count("\n") == 0, run.stderr
    assert f"{path}: model_config claims {claimed} parameters" in run.stderr, run.stderr
    assert "the data section holds only 4096 bytes" in run.stderr
    with pytest.raises(ValueError, match="claims .* parameters"):
        dn.Model.load(str(path))
