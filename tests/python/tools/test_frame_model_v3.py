"""The frame-level model's format version 3 options in the PyTorch reference
(docs/FORMAT.md 5.1): conditions on every frame, beat inputs of the predicted frame, and
the contact channels' two-bin distribution (a Bernoulli head of their own, or the ordinary
head restricted); the training windows' dropout of conditions and beats."""

import json
import math

import numpy as np
import pytest
import torch
from frame_model_testing import smooth_bins, spread_frame_model
from model_testing import spec_json

import dancelm_native as dn
from dancelm_tools.frame_model import FrameLM, beat_features

CONDITIONS = {"dancer": ["ann", "bob"], "genre": ["salsa", "krump", "house"]}


def contact_spec(contact=True):
    spec = json.loads(dn.default_spec_json("floor", contact))
    base = json.loads(spec_json(CONDITIONS))
    spec["conditions"] = base["conditions"]
    return json.dumps(spec)


def model(seed=0, contact=True, **options):
    tok_json = contact_spec(contact)
    m = spread_frame_model("frame-tiny", seed, tok_json, **options)
    return m.double(), dn.Tokenizer(tok_json)


def contact_bins(bins, B, seed=0):
    rng = np.random.default_rng(seed)
    out = bins.copy()
    out[..., :2] = np.where(rng.random(out[..., :2].shape) < 0.5, 0, B - 1)
    return out


@pytest.mark.parametrize("head", [True, False])
def test_contact_channels_have_two_bins_that_sum_to_one(head):
    net, tok = model(1, contact_head=head)
    B, C = tok.bins, tok.channels
    bins = torch.as_tensor(contact_bins(smooth_bins(10, C, B, 3), B))
    prefix = torch.as_tensor(np.asarray([tok.prefix({"genre": "krump"})]))
    with torch.no_grad():
        lp = net(prefix, bins, all_bins=True)
        picked = net(prefix, bins)
    contact = lp[..., :2, :]
    assert torch.isinf(contact[..., 1 : B - 1]).all()
    total = torch.logsumexp(contact, dim=-1)
    assert torch.allclose(total, torch.zeros_like(total), atol=1e-9)
    p_on = contact[..., B - 1].exp()
    assert p_on.std() > 0.01  # depends on the frame, not a constant
    want = lp.gather(-1, bins[..., None]).squeeze(-1)
    assert torch.allclose(picked, want, atol=1e-9)  # the target path agrees
    other = torch.logsumexp(lp[..., 2:, :], dim=-1)
    assert torch.allclose(other, torch.zeros_like(other), atol=1e-9)


def test_the_contact_head_is_a_logistic_of_the_decoder_output():
    net, tok = model(2, contact_head=True)
    assert net.head_contact.weight.shape == (2, net.config.dec_embd)
    with torch.no_grad():
        net.head_contact.weight.zero_()
        net.head_contact.bias.copy_(torch.tensor([math.log(3.0), 0.0]))
    B, C = tok.bins, tok.channels
    bins = torch.as_tensor(contact_bins(smooth_bins(6, C, B, 1), B))
    prefix = torch.as_tensor(np.asarray([tok.prefix({})]))
    with torch.no_grad():
        lp = net(prefix, bins, all_bins=True)
    assert torch.allclose(lp[..., 0, B - 1].exp(), torch.tensor(0.75, dtype=lp.dtype))
    assert torch.allclose(lp[..., 1, 0].exp(), torch.tensor(0.5, dtype=lp.dtype))


def test_frame_conditions_add_one_embedding_to_every_frame_input():
    with_fc, tok = model(3, frame_conditions=True)
    assert with_fc.temporal.cond_in.weight.shape == (
        tok.vocab_size - tok.bins - 2,
        with_fc.config.n_embd,
    )
    without, _ = model(3)
    state = {k: v for k, v in with_fc.state_dict().items() if "cond_in" not in k}
    without.load_state_dict(state)
    B, C = tok.bins, tok.channels
    bins = torch.as_tensor(contact_bins(smooth_bins(8, C, B, 2), B))
    prefix = torch.as_tensor(np.asarray([tok.prefix({"genre": "salsa", "dancer": "bob"})]))
    with torch.no_grad():
        a, b = with_fc(prefix, bins), without(prefix, bins)
        assert not torch.allclose(a, b)
        with_fc.temporal.cond_in.weight.zero_()
        assert torch.allclose(with_fc(prefix, bins), b, atol=1e-12)


def test_a_beat_reaches_the_frame_it_belongs_to_and_no_earlier_one():
    net, tok = model(4, beat_inputs=True)
    B, C, F = tok.bins, tok.channels, 12
    bins = torch.as_tensor(contact_bins(smooth_bins(F, C, B, 5), B))
    prefix = torch.as_tensor(np.asarray([tok.prefix({})]))
    bpm = np.full((1, F), 120.0)
    phase = (np.arange(F) * 120 / 60 / 30.0 % 1.0)[None]
    beats = beat_features(bpm, phase).double()
    with torch.no_grad():
        none = net(prefix, bins)
        assert torch.allclose(net(prefix, bins, beats=torch.zeros_like(beats)), none)
        with_beats = net(prefix, bins, beats=beats)
        assert not torch.allclose(with_beats, none)
        changed = beats.clone()
        changed[:, 7] = beat_features(100.0, 0.5).double()
        moved = net(prefix, bins, beats=changed)
    diff = (moved - with_beats).abs().amax(dim=-1)[0]
    assert (diff[:7] == 0).all() and diff[7] > 0  # frame 7's beat is its own, causal


def test_beat_features():
    f = beat_features(np.array([0.0, 107.5, 135.0]), np.array([0.3, 0.25, 0.0]))
    assert torch.allclose(f[0], torch.zeros(4))
    assert torch.allclose(f[1], torch.tensor([1.0, 1.0, 0.0, 0.0]), atol=1e-6)
    assert torch.allclose(f[2], torch.tensor([1.0, 0.0, 1.0, 1.0]), atol=1e-6)


def test_a_contact_head_needs_the_contact_channels():
    tok = dn.Tokenizer(contact_spec())
    with pytest.raises(ValueError, match="contact_channels"):
        from dancelm_tools.frame_model import frame_config_for

        FrameLM(
            frame_config_for(
                "frame-tiny",
                tok.vocab_size,
                tok.channels,
                tok.bins,
                tok.prefix_length,
                contact_head=True,
            ),
            contact_channels=0,
        )
