"""Model file format version 3 (docs/FORMAT.md 5): the frame-level model's frame_conditions,
beat_inputs and contact_head, tokenizer spec version 2, sampling_defaults; files of
versions 1 and 2 keep loading, and what came with version 3 is refused in them; a flat GPT
refuses contact channels and guidance."""

import json
import os

import pytest
from model_testing import spec_json, write_spread_model
from safetensors.torch import load_file, save_file

import dancelm_native as dn
from dancelm_tools.model_file import FORMAT_VERSION, read_metadata, read_model_file
from dancelm_tools.random_model import NEW_FORMAT, make_model

DEMO = os.path.join(
    os.path.dirname(__file__), "..", "..", "..", "addon", "dancelm", "models", "demo.safetensors"
)


@pytest.fixture(scope="module")
def new_format(tmp_path_factory):
    path = tmp_path_factory.mktemp("v3") / "new.safetensors"
    make_model("frame-tiny", 0, str(path), guidance=2.5, **NEW_FORMAT)
    return path


def resaved(src, dst, meta_change=None, tensor_change=None):
    with open(src, "rb") as f:
        raw = f.read()
    meta = json.loads(raw[8 : 8 + int.from_bytes(raw[:8], "little")])["__metadata__"]
    tensors = load_file(str(src))
    if meta_change:
        meta_change(meta)
    if tensor_change:
        tensor_change(tensors)
    save_file(tensors, str(dst), metadata=meta)
    return dst


def both_refuse(path, *words):
    """The native reader and the Python one both refuse the file, naming it and the words."""
    for load in (dn.Model.load, read_model_file):
        with pytest.raises(ValueError) as e:
            load(str(path))
        msg = str(e.value)
        assert str(path) in msg
        for w in words:
            assert w in msg, (load, w, msg)


def test_a_new_format_file_loads_with_every_option(new_format):
    assert FORMAT_VERSION == dn.MODEL_FORMAT_VERSION == 3
    info = dn.Model.load(str(new_format)).info()
    assert info["format_version"] == 3
    assert info["sampling_defaults"] == {"guidance": 2.5}
    assert info["beat_inputs"] and info["contact_channels"]
    cfg = info["config"]
    assert cfg["frame_conditions"] and cfg["beat_inputs"] and cfg["contact_head"]
    assert info["tokenizer"]["version"] == 2 and info["tokenizer"]["root_height"] == "floor"
    ref, meta = read_model_file(str(new_format))
    assert ref.contact_channels == 2 and ref.config.contact_head
    assert meta["sampling_defaults"] == {"guidance": 2.5}


def test_a_format_2_frame_file_still_loads(tmp_path):
    path = tmp_path / "frame.safetensors"
    make_model("frame-tiny", 0, str(path))  # version 3's fields all off

    def as_version_2(meta):  # a file as version 2 wrote it: without version 3's fields
        cfg = json.loads(meta["model_config"])
        for name in ("frame_conditions", "beat_inputs", "contact_head"):
            cfg.pop(name, None)
        meta.update(format_version="2", model_config=json.dumps(cfg))
        meta.pop("sampling_defaults", None)

    old = resaved(path, tmp_path / "v2.safetensors", as_version_2)
    model = dn.Model.load(str(old))
    info = model.info()
    assert info["format_version"] == 2 and info["architecture"] == "frame"
    assert info["sampling_defaults"] == {"guidance": 1.0}
    assert not info["beat_inputs"] and not info["contact_channels"]
    ref, _ = read_model_file(str(old))
    assert not ref.config.frame_conditions and ref.contact_channels == 0
    assert len(model.generate(3, seed=0)[0].trans) == 3


def test_the_bundled_model_uses_the_rounds_format():
    if not os.path.exists(DEMO):
        pytest.skip(f"{DEMO} is not in this checkout")
    info = dn.Model.load(DEMO).info()
    assert info["format_version"] == FORMAT_VERSION and info["architecture"] == "frame"
    assert info["beat_inputs"] and info["contact_channels"]
    assert info["tokenizer"]["root_height"] == "floor"
    assert info["sampling_defaults"]["guidance"] > 1.0  # it recommends guidance
    cfg = read_metadata(DEMO)["model_config"]
    assert cfg["frame_conditions"] and cfg["contact_head"]


def test_a_format_2_flat_file_still_loads(tmp_path):
    path = tmp_path / "gpt.safetensors"
    write_spread_model(path, "tiny", 1)
    old = resaved(path, tmp_path / "v2.safetensors", lambda m: m.update(format_version="2"))
    assert dn.Model.load(str(old)).info()["format_version"] == 2


@pytest.mark.parametrize("field", ["frame_conditions", "beat_inputs"])
def test_a_version_3_field_in_a_version_2_file_is_refused(tmp_path, field):
    path = tmp_path / "v3.safetensors"
    make_model("frame-tiny", 0, str(path), **{field: True})  # a version 1 tokenizer spec
    old = resaved(path, tmp_path / "bad.safetensors", lambda m: m.update(format_version="2"))
    both_refuse(old, field, "3")


def test_sampling_defaults_and_a_version_2_spec_need_version_3(tmp_path):
    path = tmp_path / "ok.safetensors"
    make_model("frame-tiny", 0, str(path), guidance=2.0)
    bad = resaved(path, tmp_path / "a.safetensors", lambda m: m.update(format_version="2"))
    both_refuse(bad, "sampling_defaults", "3")
    floor = tmp_path / "floor.safetensors"
    make_model("frame-tiny", 0, str(floor), root_height="floor")
    both_refuse(
        resaved(floor, tmp_path / "b.safetensors", lambda m: m.update(format_version="2")),
        "tokenizer",
        "3",
    )


@pytest.mark.parametrize("value", ["11", "-1", '"high"'])
def test_a_guidance_outside_its_limits_is_refused(new_format, tmp_path, value):
    bad = resaved(
        new_format,
        tmp_path / "g.safetensors",
        lambda m: m.update(sampling_defaults='{"guidance": ' + value + "}"),
    )
    both_refuse(bad, "guidance")


def test_a_flat_model_refuses_guidance_and_contact_channels(tmp_path):
    path = tmp_path / "gpt.safetensors"
    write_spread_model(path, "tiny", 2)
    guided = resaved(
        path, tmp_path / "g.safetensors", lambda m: m.update(sampling_defaults='{"guidance": 2}')
    )
    both_refuse(guided, "guidance", "flat GPT")
    # A contact spec of the same vocabulary under a flat GPT.
    contact = json.loads(dn.default_spec_json("absolute", True))
    contact["conditions"] = json.loads(spec_json())["conditions"]
    bad = resaved(
        path, tmp_path / "c.safetensors", lambda m: m.update(tokenizer=json.dumps(contact))
    )
    both_refuse(bad, "contact channels")
    with pytest.raises(ValueError, match="frame"):
        make_model("tiny", 0, str(tmp_path / "x.safetensors"), contact_channels=True)


def test_make_model_writes_the_new_format(tmp_path):
    import subprocess
    import sys

    out = tmp_path / "cli.safetensors"
    script = os.path.join(os.path.dirname(__file__), "..", "..", "..", "scripts", "make_model.py")
    subprocess.run(
        [
            sys.executable,
            script,
            "--config",
            "frame-tiny",
            "--out",
            str(out),
            "--new-format",
            "--guidance",
            "3",
        ],
        check=True,
        capture_output=True,
    )
    info = dn.Model.load(str(out)).info()
    assert info["config"]["contact_head"] and info["tokenizer"]["contact_channels"]
    assert info["sampling_defaults"]["guidance"] == 3.0
