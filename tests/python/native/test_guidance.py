"""Classifier-free guidance and beats in the native sampler (docs/FORMAT.md 5.2): guidance 1
is no guidance, exactly; guidance moves the distribution in the conditioned direction;
greedy guided sampling follows the PyTorch reference mixing l_u + s (l_c - l_u); beats reach
the sampler; the model file's recommended guidance is the default; a flat model and a
model without beat inputs refuse what they cannot do, naming it."""

import json

import numpy as np
import pytest
import torch
from frame_model_testing import write_spread_frame_model
from model_testing import spec_json, write_spread_model
from safetensors import safe_open
from safetensors.torch import load_file, save_file

import dancelm_native as dn
from dancelm_tools.frame_model import beat_features
from dancelm_tools.random_model import make_model

GENRES = {"genre": ["salsa", "krump", "house"], "dancer": ["ann", "bob"]}


def new_spec():
    spec = json.loads(dn.default_spec_json("floor", True))
    spec["conditions"] = json.loads(spec_json(GENRES))["conditions"]
    return json.dumps(spec)


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    path = tmp_path_factory.mktemp("guidance") / "v3.safetensors"
    ref = write_spread_frame_model(
        path,
        "frame-tiny",
        7,
        new_spec(),
        frame_conditions=True,
        beat_inputs=True,
        contact_head=True,
    )
    return ref.double(), dn.Model.load(str(path)), path


def grid_beats(frames, bpm, first_beat=0.0, fps=30.0):
    f = np.arange(frames)
    phase = ((f - first_beat) * bpm / (60.0 * fps)) % 1.0
    return beat_features(np.full(frames, bpm), phase)[None].double()


def guided(ref, tok, bins, conditions, s, beats=None):
    """The reference's guided log-probabilities of every frame (teacher-forced on bins):
    log_softmax over the allowed bins of l_u + s (l_c - l_u)."""
    x = torch.as_tensor(bins)[None]
    with torch.no_grad():
        lc = ref(
            torch.as_tensor(np.asarray([tok.prefix(conditions)])), x, all_bins=True, beats=beats
        )[0]
        lu = ref(torch.as_tensor(np.asarray([tok.prefix({})])), x, all_bins=True)[0]
    allowed = torch.isfinite(lc)
    mixed = torch.where(allowed, lu + s * (lc - lu), torch.full_like(lc, -np.inf))
    return torch.log_softmax(mixed, dim=-1).numpy()


def test_guidance_1_is_no_guidance_exactly(pair):
    _, model, _ = pair
    kw = dict(conditions={"genre": "krump"}, seed=3, variations=2, return_tokens=True, bpm=110)
    plain = model.generate(30, **kw)[1]
    one = model.generate(30, guidance=1.0, **kw)[1]
    for a, b in zip(plain, one):
        assert np.array_equal(a, b)
    other = model.generate(30, guidance=3.0, **kw)[1]
    assert any(not np.array_equal(a, b) for a, b in zip(plain, other))


def test_greedy_guided_sampling_follows_the_reference(pair):
    ref, model, _ = pair
    tok = model.tokenizer
    cond = {"genre": "house", "dancer": "bob"}
    for s in (0.0, 2.5):
        tokens = model.generate(
            24,
            conditions=cond,
            temperature=0,
            guidance=s,
            bpm=120,
            first_beat=2,
            # The contact step re-bins the solved root: greedy tokens are the argmax only
            # without it.
            feet_on_floor=False,
            return_tokens=True,
        )[1][0]
        bins = np.asarray(tokens).reshape(24, -1)[:, :-1]
        lp = guided(ref, tok, bins, cond, s, grid_beats(24, 120, 2))
        assert np.array_equal(lp.argmax(-1), bins), s


def test_guidance_moves_the_distribution_towards_the_conditions(pair):
    """Scored by the conditioned reference, guided samples are more likely than unguided
    ones, and the guided log-probabilities lie beyond the conditioned ones on the line
    from the unconditioned ones."""
    ref, model, _ = pair
    tok = model.tokenizer
    cond = {"genre": "krump"}

    frames = 30  # within the window, for the reference

    def gain(tokens):
        bins = np.asarray(tokens).reshape(frames, -1)[:, :-1]
        x = torch.as_tensor(bins)[None]
        with torch.no_grad():
            lc = ref(torch.as_tensor(np.asarray([tok.prefix(cond)])), x)[0].sum().item()
            lu = ref(torch.as_tensor(np.asarray([tok.prefix({})])), x)[0].sum().item()
        return lc - lu

    def mean_gain(s):
        out = model.generate(
            frames, conditions=cond, guidance=s, seed=5, variations=6, return_tokens=True
        )[1]
        return np.mean([gain(t) for t in out])

    assert mean_gain(4.0) > mean_gain(1.0) > mean_gain(0.0)


def test_the_files_recommended_guidance_is_the_default(pair, tmp_path):
    _, _, src = pair
    path = tmp_path / "g.safetensors"
    with safe_open(str(src), "pt") as f:
        meta = f.metadata()
    save_file(
        load_file(str(src)), str(path), metadata={**meta, "sampling_defaults": '{"guidance": 3}'}
    )
    model = dn.Model.load(str(path))
    assert model.info()["sampling_defaults"] == {"guidance": 3.0}
    kw = dict(conditions={"genre": "salsa"}, seed=2, return_tokens=True)
    default = model.generate(20, **kw)[1][0]
    assert np.array_equal(default, model.generate(20, guidance=3.0, **kw)[1][0])
    assert not np.array_equal(default, model.generate(20, guidance=1.0, **kw)[1][0])


def test_beats_reach_the_sampler(pair):
    _, model, _ = pair
    kw = dict(seed=4, return_tokens=True)
    none = model.generate(20, **kw)[1][0]
    assert np.array_equal(none, model.generate(20, bpm=0, **kw)[1][0])
    beat = model.generate(20, bpm=120, **kw)[1][0]
    assert not np.array_equal(none, beat)
    times = model.generate(20, beat_frames=[0, 15, 30], **kw)[1][0]
    assert np.array_equal(beat, times)  # the same grid, written as beat times


def test_contact_channels_are_sampled_from_their_two_bins(pair):
    _, model, _ = pair
    tok = model.tokenizer
    for tokens in model.generate(30, seed=9, variations=3, return_tokens=True)[1]:
        bins = np.asarray(tokens).reshape(30, -1)[:, :2]
        assert set(np.unique(bins)) <= {0, tok.bins - 1}
    contacts = tok.decode_contacts(tokens)
    assert contacts.shape == (30, 2)


def test_a_model_without_beat_inputs_refuses_beats(tmp_path):
    path = tmp_path / "nobeat.safetensors"
    make_model("frame-tiny", 1, str(path))
    with pytest.raises(ValueError, match="bpm"):
        dn.Model.load(str(path)).generate(5, bpm=100)


def test_a_flat_model_refuses_guidance_and_beats_naming_them(tmp_path):
    path = tmp_path / "flat.safetensors"
    write_spread_model(path, "tiny", 1)
    flat = dn.Model.load(str(path))
    with pytest.raises(ValueError, match="guidance"):
        flat.generate(3, guidance=2.0)
    with pytest.raises(ValueError, match="bpm"):
        flat.generate(3, bpm=120)
    with pytest.raises(ValueError, match="beat_frames"):
        flat.generate(3, beat_frames=[0, 10])
    assert len(flat.generate(3, guidance=1.0)[0].trans) == 3


def test_scoring_with_beats_equals_the_reference(pair):
    from dancelm_tools.frame_training import frame_sliding_bits

    ref, model, _ = pair
    tok = model.tokenizer
    frames = 50  # beyond the window: it slides
    clip = model.generate(frames, seed=1, feet_on_floor=False)[0]  # the clip as before
    bpm = np.full(frames, 118.0)
    phase = (np.arange(frames) * 118.0 / 60.0 / tok.fps + 0.1) % 1.0
    cond = {"genre": "salsa"}
    report = model.score(clip, cond, frame_bpm=bpm, frame_phase=phase)
    assert report["window_slides"] > 0
    ids = tok.encode(clip, cond)
    want = frame_sliding_bits(
        ref, ids, tok.prefix_length, tok.channels, beats=np.stack([bpm, phase], axis=1)
    )
    got = np.asarray(report["token_bits"]).reshape(frames, tok.tokens_per_frame)[:, :-1]
    assert np.abs(got - want).max() <= 1e-4
    no_beat = np.asarray(model.score(clip, cond)["token_bits"]).reshape(frames, -1)[:, :-1]
    assert np.abs(no_beat - got).max() > 1e-3  # the beats were used
    contact = report["per_joint_bits_per_frame"]["contact"]
    assert contact == pytest.approx(want[:, :2].sum() / frames, rel=1e-6)
    assert report["bits_per_frame_without_contact"] == pytest.approx(
        report["bits_per_frame"] - contact
    )
