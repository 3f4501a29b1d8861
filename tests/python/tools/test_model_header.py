"""The one Python reader of a model file's header (dancelm_tools/model_header.py): the same
metadata as the safetensors package reads, the same header cap as the native reader, and a
clear refusal of what is not a safetensors file."""

import json
import struct

import pytest
import torch
from model_testing import spec_json, spread_model
from safetensors import safe_open

import dancelm_native as dn
from dancelm_tools.model_file import read_metadata, write_model_file
from dancelm_tools.model_header import MAX_HEADER_BYTES, read_header_metadata


@pytest.fixture(scope="module")
def model_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("header") / "tiny.safetensors"
    spec = spec_json({"dancer": ["alice", "bob"]})
    write_model_file(str(path), spread_model("tiny", 4, spec), spec, {"data": "test"})
    return path


def test_the_header_cap_is_the_native_readers():
    assert MAX_HEADER_BYTES == dn.SAFETENSORS_MAX_HEADER_BYTES


def test_metadata_as_the_safetensors_package_reads_it(model_path):
    with safe_open(str(model_path), framework="pt") as f:
        expected = f.metadata()
    meta = read_header_metadata(str(model_path))
    assert meta == expected
    assert json.loads(meta["tokenizer"])["conditions"]["dancer"] == ["none", "alice", "bob"]
    assert read_metadata(str(model_path))["conditioning"] == json.loads(meta["conditioning"])


def test_a_header_without_metadata_reads_as_empty(tmp_path):
    from safetensors.torch import save_file

    plain = tmp_path / "plain.safetensors"
    save_file({"x": torch.zeros(2)}, str(plain))
    assert read_header_metadata(str(plain)) == {}
    with pytest.raises(ValueError, match=f"{plain}: not a dancelm model file"):
        read_metadata(str(plain))


def _claiming(path, length: int, body: bytes = b"", size: int = 0):
    path.write_bytes(struct.pack("<Q", length) + body)
    if size:
        with open(path, "r+b") as f:
            f.truncate(size)  # sparse: no disk written
    return path


@pytest.mark.parametrize(
    "content, message",
    [
        (b"", "shorter than a safetensors header"),
        (b"abc", "shorter than a safetensors header"),
        (struct.pack("<Q", 40) + b"{}", "header length does not fit the file"),
        (struct.pack("<Q", 10) + b"not json!!", "not valid JSON"),
        (struct.pack("<Q", 2) + b"[]", "not a JSON object"),
        (struct.pack("<Q", 24) + b'{"__metadata__":{"a":1}}', "'__metadata__' is not a map"),
    ],
)
def test_what_is_not_a_safetensors_header_is_refused(tmp_path, content, message):
    bad = tmp_path / "bad.safetensors"
    bad.write_bytes(content)
    with pytest.raises(ValueError, match=message):
        read_header_metadata(str(bad))
    with pytest.raises(ValueError, match=str(bad)):  # read_metadata names the file
        read_metadata(str(bad))


def test_a_header_past_the_cap_is_refused_by_both_readers(tmp_path):
    """A header one byte longer than the cap, in a (sparse) file long enough to hold it, is
    refused before it is read, by the Python reader and the native one alike."""
    bad = _claiming(
        tmp_path / "long.safetensors", MAX_HEADER_BYTES + 1, b"{", MAX_HEADER_BYTES + 64
    )
    with pytest.raises(ValueError, match="header length does not fit"):
        read_header_metadata(str(bad))
    with pytest.raises(ValueError, match=f"header length {MAX_HEADER_BYTES + 1}"):
        dn.Model.load(str(bad))
