"""The model file: written by the safetensors package, read by the project's own C++ reader (and
by scripts/dancelm_tools/model_file.py); every kind of bad file is an error naming file and
problem."""

import json
import struct

import numpy as np
import pytest
import torch
from model_testing import spec_json, spread_model
from safetensors.torch import load_file, save_file

import dancelm_native as dn
from dancelm_tools.model_file import (
    FORMAT_VERSION,
    read_metadata,
    read_model_file,
    write_model_file,
)


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    path = tmp_path_factory.mktemp("model_file") / "good.safetensors"
    model = spread_model("tiny", 3, spec_json({"dancer": ["alice"]}))
    write_model_file(
        str(path),
        model,
        spec_json({"dancer": ["alice"]}),
        {"data": "test", "steps": 12, "bits_per_frame": 99.5},
    )
    return path


def parts(path):
    raw = path.read_bytes()
    n = struct.unpack("<Q", raw[:8])[0]
    return json.loads(raw[8 : 8 + n]), raw[8 + n :]


def rewrite(path, header, data):
    text = json.dumps(header).encode()
    path.write_bytes(struct.pack("<Q", len(text)) + text + data)


def resave(src, dst, change_tensors=None, change_meta=None):
    tensors = load_file(str(src))
    meta = parts(src)[0]["__metadata__"]
    if change_tensors:
        change_tensors(tensors)
    if change_meta:
        change_meta(meta)
    save_file(tensors, str(dst), metadata=meta)


def load_error(path):
    with pytest.raises(ValueError) as e:
        dn.Model.load(str(path))
    assert str(path) in str(e.value)  # every message names the file
    return str(e.value)


def test_round_trip_native_and_python(good):
    m = dn.Model.load(str(good))
    info = m.info()
    assert info["format_version"] == FORMAT_VERSION == dn.MODEL_FORMAT_VERSION
    assert info["architecture"] == m.architecture == "gpt"
    assert info["config"] == {
        "architecture": "gpt",
        "vocab_size": m.vocab_size,
        "block_size": 256,
        "n_layer": 2,
        "n_head": 4,
        "n_embd": 64,
    }
    assert info["parameters"] == sum(t.numel() for t in load_file(str(good)).values())
    assert info["vocabulary"]["conditioning"]["dancer"] == ["none", "alice"]
    assert info["provenance"] == {"bits_per_frame": 99.5, "data": "test", "steps": 12}
    assert info["tokenizer"]["joints"] == m.tokenizer.joints
    ref, meta = read_model_file(str(good))
    assert meta["model_config"] == info["config"]
    assert meta["conditioning"] == info["vocabulary"]["conditioning"]


def test_truncated_file(good, tmp_path):
    bad = tmp_path / "truncated.safetensors"
    bad.write_bytes(good.read_bytes()[:-100])
    assert "truncated" in load_error(bad)


def test_header_lying_about_tensor_sizes(good, tmp_path):
    header, data = parts(good)
    name = "transformer.h.0.mlp.c_fc.weight"
    begin, end = header[name]["data_offsets"]
    header[name]["data_offsets"] = [begin, end + 4]
    bad = tmp_path / "lying.safetensors"
    rewrite(bad, header, data)
    msg = load_error(bad)
    assert name in msg and "bytes" in msg


def test_header_length_beyond_the_file(good, tmp_path):
    raw = good.read_bytes()
    bad = tmp_path / "length.safetensors"
    bad.write_bytes(struct.pack("<Q", len(raw) * 2) + raw[8:])
    assert "header length" in load_error(bad)


def test_offsets_beyond_the_data(good, tmp_path):
    header, data = parts(good)
    name = "transformer.ln_f.bias"
    size = header[name]["data_offsets"][1] - header[name]["data_offsets"][0]
    header[name]["data_offsets"] = [len(data), len(data) + size]
    bad = tmp_path / "offsets.safetensors"
    rewrite(bad, header, data)
    assert name in load_error(bad)


def test_missing_tensor(good, tmp_path):
    bad = tmp_path / "missing.safetensors"
    resave(good, bad, lambda t: t.pop("transformer.h.1.attn.c_proj.bias"))
    assert "missing tensor 'transformer.h.1.attn.c_proj.bias'" in load_error(bad)


def test_unexpected_tensor(good, tmp_path):
    bad = tmp_path / "extra.safetensors"
    resave(good, bad, lambda t: t.update({"lm_head.weight": torch.zeros(3)}))
    assert "unexpected tensor 'lm_head.weight'" in load_error(bad)


def test_wrong_dtype(good, tmp_path):
    bad = tmp_path / "dtype.safetensors"
    name = "transformer.wpe.weight"
    resave(good, bad, lambda t: t.update({name: t[name].to(torch.int32)}))
    msg = load_error(bad)
    assert name in msg and "I32" in msg


def test_wrong_shape(good, tmp_path):
    bad = tmp_path / "shape.safetensors"
    name = "transformer.h.0.ln_1.weight"
    resave(good, bad, lambda t: t.update({name: torch.ones(65)}))
    msg = load_error(bad)
    assert name in msg and "[65]" in msg and "[64]" in msg


def test_half_precision_weights_load_as_float(good, tmp_path):
    half = tmp_path / "half.safetensors"
    resave(good, half, lambda t: t.update({k: v.to(torch.bfloat16) for k, v in t.items()}))
    a, b = dn.Model.load(str(good)), dn.Model.load(str(half))
    ids = np.arange(40, dtype=np.int32)[None] % a.vocab_size
    la, lb = a.decoder().feed(ids), b.decoder().feed(ids)
    assert 0 < np.abs(la - lb).max() < 0.1 * np.abs(la).max()


def test_version_from_the_future(good, tmp_path):
    bad = tmp_path / "future.safetensors"
    resave(good, bad, change_meta=lambda m: m.update({"format_version": str(FORMAT_VERSION + 1)}))
    assert "newer" in load_error(bad)
    with pytest.raises(ValueError, match="newer"):
        read_metadata(str(bad))


def test_not_a_dancelm_model(good, tmp_path):
    bad = tmp_path / "plain.safetensors"
    save_file({"x": torch.zeros(2)}, str(bad))
    assert "not a dancelm model file" in load_error(bad)


@pytest.mark.parametrize(
    "content",
    [
        b"",
        b"abc",
        b"HIERARCHY\nROOT Hips\n{\n" * 20,
        struct.pack("<Q", 10) + b"not json!!" + b"\0" * 8,
    ],
)
def test_not_safetensors_at_all(tmp_path, content):
    bad = tmp_path / "garbage.safetensors"
    bad.write_bytes(content)
    msg = load_error(bad)
    assert "safetensors" in msg or "JSON" in msg


def test_vocabulary_disagreeing_with_the_tokenizer(good, tmp_path):
    bad = tmp_path / "vocab.safetensors"
    resave(
        good,
        bad,
        change_meta=lambda m: m.update({"tokenizer": spec_json({"dancer": ["alice", "bob"]})}),
    )
    assert "vocab" in load_error(bad)


def test_missing_file(tmp_path):
    assert "cannot open" in load_error(tmp_path / "nothing.safetensors")


def test_version_1_files_still_load(good, tmp_path):
    """A file as the first release wrote it: format_version 1, no architecture field."""
    old = tmp_path / "v1.safetensors"

    def as_v1(meta):
        cfg = json.loads(meta["model_config"])
        cfg.pop("architecture")
        meta.update({"format_version": "1", "model_config": json.dumps(cfg)})

    resave(good, old, change_meta=as_v1)
    a, b = dn.Model.load(str(good)), dn.Model.load(str(old))
    assert b.info()["format_version"] == 1 and b.architecture == "gpt"
    ids = np.arange(40, dtype=np.int32)[None] % a.vocab_size
    assert np.array_equal(a.decoder().feed(ids), b.decoder().feed(ids))
    ref, meta = read_model_file(str(old))
    assert meta["format_version"] == 1 and type(ref).__name__ == "GPT"


def test_unknown_architecture(good, tmp_path):
    bad = tmp_path / "arch.safetensors"

    def change(meta):
        cfg = json.loads(meta["model_config"])
        cfg["architecture"] = "rnn"
        meta["model_config"] = json.dumps(cfg)

    resave(good, bad, change_meta=change)
    msg = load_error(bad)
    assert "'architecture'" in msg and "rnn" in msg


def test_a_written_model_file_is_readable_by_everyone_and_leaves_no_temporary(good):
    # Written through a private temporary file, then renamed: the file itself is shared
    # (an add-on's model folder may be installed by one user and read by another).
    assert good.stat().st_mode & 0o777 == 0o644
    assert [p.name for p in good.parent.iterdir()] == ["good.safetensors"]
