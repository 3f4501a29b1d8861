"""The optional model-file metadata key `conditioning_labels` (display names of conditioning
values): written by scripts/dancelm_tools/model_file.py, read and checked by the native reader,
returned by Model.info(); malformed labels are errors naming the file and the field."""

import json
import struct

import pytest
from model_testing import spec_json, spread_model

import dancelm_native as dn
from dancelm_tools.model_file import write_model_file

SPEC = spec_json({"genre": ["salsa", "walk"], "dancer": ["cmu60"]})
LABELS = {
    "genre": {
        "salsa": {"label": "Salsa (CMU subjects 60/61)", "description": "Couple dance, 120 bpm"},
        "walk": {"label": "Walk"},
    },
    "dancer": {"none": {"label": "Anyone"}},
}


@pytest.fixture(scope="module")
def model():
    return spread_model("tiny", 1, SPEC)


def write(path, model, labels):
    write_model_file(str(path), model, SPEC, {"kind": "test"}, conditioning_labels=labels)
    return path


def with_raw_labels(src, dst, text):
    """A copy of `src` whose metadata holds `text` as conditioning_labels, bypassing the
    writer's own check (what a foreign writer could produce)."""
    raw = src.read_bytes()
    n = struct.unpack("<Q", raw[:8])[0]
    header = json.loads(raw[8 : 8 + n])
    header["__metadata__"]["conditioning_labels"] = text
    head = json.dumps(header).encode()
    head += b" " * ((8 - len(head) % 8) % 8)
    dst.write_bytes(struct.pack("<Q", len(head)) + head + raw[8 + n :])
    return dst


def test_labels_round_trip_through_the_native_reader(model, tmp_path):
    info = dn.Model.load(str(write(tmp_path / "labelled.safetensors", model, LABELS))).info()
    assert info["conditioning_labels"] == {
        "genre": {
            "salsa": {
                "label": "Salsa (CMU subjects 60/61)",
                "description": "Couple dance, 120 bpm",
            },
            "walk": {"label": "Walk", "description": ""},
        },
        "dancer": {"none": {"label": "Anyone", "description": ""}},
    }


def test_files_without_the_key_have_no_labels(model, tmp_path):
    path = tmp_path / "plain.safetensors"
    write_model_file(str(path), model, SPEC, {"kind": "test"})
    raw = path.read_bytes()
    assert (
        "conditioning_labels"
        not in json.loads(raw[8 : 8 + struct.unpack("<Q", raw[:8])[0]])["__metadata__"]
    )
    assert dn.Model.load(str(path)).info()["conditioning_labels"] == {}


@pytest.mark.parametrize(
    "text, field",
    [
        ("[1, 2]", "must be a JSON object"),
        ("{not json", "is not valid JSON"),
        ('{"style": {}}', "conditioning_labels.style: 'style' is not a conditioning group"),
        ('{"genre": ["salsa"]}', "conditioning_labels.genre must be an object"),
        (
            '{"genre": {"polka": {"label": "Polka"}}}',
            "conditioning_labels.genre.polka: 'polka' is not a genre value",
        ),
        ('{"genre": {"salsa": "Salsa"}}', "conditioning_labels.genre.salsa must be an object"),
        (
            '{"genre": {"salsa": {"description": "no label"}}}',
            "conditioning_labels.genre.salsa.label must be a non-empty",
        ),
        (
            '{"genre": {"salsa": {"label": ""}}}',
            "conditioning_labels.genre.salsa.label must be a non-empty",
        ),
        (
            '{"genre": {"salsa": {"label": "Salsa", "description": 3}}}',
            "conditioning_labels.genre.salsa.description",
        ),
    ],
)
def test_malformed_labels_name_the_file_and_field(model, tmp_path, text, field):
    good = write(tmp_path / "good.safetensors", model, None)
    bad = with_raw_labels(good, tmp_path / "bad.safetensors", text)
    with pytest.raises(ValueError) as e:
        dn.Model.load(str(bad))
    assert str(bad) in str(e.value) and field in str(e.value), str(e.value)


@pytest.mark.parametrize(
    "labels, field",
    [
        ({"genre": {"polka": {"label": "Polka"}}}, "conditioning_labels.genre.polka"),
        ({"style": {}}, "conditioning_labels.style"),
        ({"genre": {"salsa": {"label": ""}}}, "conditioning_labels.genre.salsa.label"),
    ],
)
def test_the_writer_refuses_labels_the_reader_would_refuse(model, tmp_path, labels, field):
    path = tmp_path / "refused.safetensors"
    with pytest.raises(ValueError, match=field.replace(".", r"\.")):
        write(path, model, labels)
    assert not path.exists()
