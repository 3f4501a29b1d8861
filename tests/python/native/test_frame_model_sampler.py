"""The frame-level model's own guarantees beyond the shared sampler surface
(test_sampler.py runs on both architectures): scoring equals the PyTorch reference across
sliding windows, controlled joints come first in each frame's order (so every sampled
channel sees the animator's keys of the same frame), greedy sampling follows the reference
position by position, threads do not change results, the model file records and checks the
architecture, and float16 storage halves the file."""

import json
import os

import numpy as np
import pytest
import torch
from frame_model_testing import write_spread_frame_model
from model_testing import spec_json, write_spread_model
from safetensors.torch import load_file, save_file

import dancelm_native as dn
from dancelm_tools.frame_model import controlled_first_order
from dancelm_tools.frame_training import frame_sliding_bits

ARMS = ["left_shoulder", "right_shoulder", "left_elbow", "right_elbow"]


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    path = tmp_path_factory.mktemp("frame") / "frame-tiny.safetensors"
    ref = write_spread_frame_model(path, "frame-tiny", 5, spec_json({"genre": ["salsa", "walk"]}))
    return ref.double(), dn.Model.load(str(path)), path


def arm_channels(tok):
    return [c for j in ARMS for c in tok.joint_channels(j)]


@pytest.mark.parametrize("frames,keep", [(20, 0), (75, 0), (75, 1), (75, 9)])
def test_score_equals_the_reference_with_sliding_windows(pair, frames, keep):
    ref, model, _ = pair
    tok = model.tokenizer
    clip = model.generate(frames, seed=3, temperature=0.8)[0]
    report = model.score(clip, {"genre": "walk"}, keep_frames=keep)
    assert (report["window_slides"] > 0) == (frames > model.window_frames)
    ids = tok.encode(clip, {"genre": "walk"})
    want = frame_sliding_bits(ref, ids, tok.prefix_length, tok.channels, keep=keep)
    got = np.asarray(report["token_bits"]).reshape(frames, tok.tokens_per_frame)
    assert np.abs(got[:, :-1] - want).max() <= 1e-4
    assert np.all(got[:, -1] == 0.0)  # separators are implied: they cost nothing
    assert report["bits_per_frame"] == pytest.approx(want.sum() / frames, rel=1e-7)


def test_controlled_first_order_changes_what_the_other_channels_see(pair):
    ref, model, _ = pair
    tok = model.tokenizer
    clip = model.generate(30, seed=4)[0]
    canonical = np.asarray(model.score(clip)["token_bits"]).reshape(30, -1)[:, :-1]
    empty = np.asarray(model.score(clip, first_joints=[])["token_bits"]).reshape(30, -1)[:, :-1]
    assert np.array_equal(canonical, empty)  # nothing controlled: the canonical order
    first = np.asarray(model.score(clip, first_joints=ARMS)["token_bits"]).reshape(30, -1)[:, :-1]
    free = [c for c in range(tok.channels) if c not in arm_channels(tok)]
    assert not np.allclose(first[:, free], canonical[:, free], atol=1e-3)
    # ... and it is the reference's likelihood in that order.
    order = controlled_first_order(tok.channels, arm_channels(tok))
    ids = tok.encode(clip, {})
    want = frame_sliding_bits(ref, ids, tok.prefix_length, tok.channels, order=order)
    assert np.abs(first - want).max() <= 1e-4


def test_greedy_generation_with_controlled_arms_follows_the_reference(pair):
    ref, model, _ = pair
    tok = model.tokenizer
    keys = model.generate(25, seed=8)[0]
    clips, tokens = model.generate(
        25, control=keys, control_joints=ARMS, temperature=0, return_tokens=True
    )
    bins = np.asarray(tokens[0]).reshape(25, -1)[:, :-1]
    arms = arm_channels(tok)
    assert np.array_equal(bins[:, arms], tok.encode_frames(keys).reshape(25, -1)[:, arms])
    order = controlled_first_order(tok.channels, arms)
    prefix = torch.as_tensor(np.asarray([tok.prefix({})]))
    with torch.no_grad():
        lp = ref(prefix, torch.as_tensor(bins)[None], torch.as_tensor(order)[None], all_bins=True)[
            0
        ].numpy()
    free = [c for c in range(tok.channels) if c not in arms]
    assert np.array_equal(lp.argmax(-1)[:, free], bins[:, free])
    # In the canonical order the arms would come after some of those channels: the choices
    # differ, so the controlled-first order is what generation used.
    with torch.no_grad():
        lp_c = ref(prefix, torch.as_tensor(bins)[None], all_bins=True)[0].numpy()
    assert not np.array_equal(lp_c.argmax(-1)[:, free], bins[:, free])


def test_controlled_joints_come_back_exactly_as_keyed(pair):
    _, model, _ = pair
    keys = model.generate(20, seed=2, temperature=0.7)[0]
    # Keys off the bin centres, and beyond the model's ranges for one elbow frame.
    rot = np.array(keys.rotations)
    rot[:, 18] += 0.0123
    rot[5, 19] = [0.0, 0.0, 3.0]
    keys = dn.Clip(keys.fps, keys.trans, rot)
    out = model.generate(20, control=keys, control_joints=ARMS + ["root"], seed=1)[0]
    names = dn.smpl_joint_names()
    for joint in ARMS + ["left_collar", "right_collar"]:  # collars are folded into shoulders
        j = names.index(joint)
        assert np.allclose(np.asarray(out.rotations)[:, j], rot[:, j], atol=1e-9), joint
    assert np.allclose(out.trans, keys.trans, atol=1e-9)


def test_results_do_not_depend_on_threads(pair):
    _, model, _ = pair
    a = model.generate(40, seed=11, variations=3, threads=1, return_tokens=True)[1]
    b = model.generate(40, seed=11, variations=3, threads=2, return_tokens=True)[1]
    for x, y in zip(a, b):
        assert np.array_equal(x, y)


def test_info_names_the_architecture(pair):
    _, model, path = pair
    info = model.info()
    assert info["architecture"] == model.architecture == "frame"
    assert info["config"]["architecture"] == "frame"
    assert info["window_frames"] == model.window_frames == info["config"]["block_frames"]
    assert info["parameters"] == sum(t.numel() for t in load_file(str(path)).values())
    with pytest.raises(ValueError, match="frame-level model"):
        model.decoder(1)


def test_a_flat_model_refuses_a_channel_order(tmp_path):
    path = tmp_path / "flat.safetensors"
    write_spread_model(path, "tiny", 1)
    flat = dn.Model.load(str(path))
    clip = flat.generate(3, seed=1)[0]
    with pytest.raises(ValueError, match="frame-level model"):
        flat.score(clip, first_joints=ARMS)


def edited(src, dst, change):
    raw = src.read_bytes()
    meta = json.loads(raw[8 : 8 + int.from_bytes(raw[:8], "little")])["__metadata__"]
    cfg = json.loads(meta["model_config"])
    change(cfg)
    meta["model_config"] = json.dumps(cfg)
    save_file(load_file(str(src)), str(dst), metadata=meta)
    return dst


@pytest.mark.parametrize(
    "change,words",
    [
        (lambda c: c.pop("dec_embd"), ["lacks", "'dec_embd'"]),
        (lambda c: c.update(mixtures="four"), ["'mixtures'", "integer"]),
        (lambda c: c.update(softmax=1), ["'softmax'", "true or false"]),
        (lambda c: c.update(channels=40), ["channels", "40", "43"]),
        (lambda c: c.update(prefix=4), ["prefix"]),
        (lambda c: c.update(mixtures=0, softmax=False), ["mixtures", "softmax"]),
        (lambda c: c.update(dec_head=5), ["dec_embd", "dec_head"]),
        (lambda c: c.update(n_layer=2**21), ["'n_layer'"]),
        (lambda c: c.update(extra=1), ["unknown field", "'extra'"]),
        (lambda c: c.update(block_frames=64), ["temporal.wpe.weight", "shape"]),
    ],
)
def test_a_bad_architecture_header_is_an_error_naming_the_field(pair, tmp_path, change, words):
    _, _, path = pair
    bad = edited(path, tmp_path / "bad.safetensors", change)
    with pytest.raises(ValueError) as e:
        dn.Model.load(str(bad))
    msg = str(e.value)
    assert str(bad) in msg
    for w in words:
        assert w in msg, (w, msg)


def test_float16_storage_halves_the_file_and_matches_its_reference(tmp_path):
    full, half = tmp_path / "f32.safetensors", tmp_path / "f16.safetensors"
    write_spread_frame_model(full, "frame-tiny", 3)
    ref = write_spread_frame_model(half, "frame-tiny", 3, dtype="float16").double()
    assert os.path.getsize(half) < 0.6 * os.path.getsize(full)
    model = dn.Model.load(str(half))
    tok = model.tokenizer
    clip = model.generate(12, seed=1)[0]
    want = frame_sliding_bits(ref, tok.encode(clip, {}), tok.prefix_length, tok.channels)
    got = np.asarray(model.score(clip)["token_bits"]).reshape(12, -1)[:, :-1]
    assert np.abs(got - want).max() <= 1e-4
