"""Scoring: the native bits equal the PyTorch reference's per-token log-probabilities on
the same weights, inside one window and across sliding windows."""

import math

import numpy as np
import pytest
import torch
from model_testing import spec_json, write_spread_model

import dancelm_native as dn


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    path = tmp_path_factory.mktemp("score") / "tiny.safetensors"
    ref = write_spread_model(path, "tiny", 11, spec_json({"genre": ["salsa", "tango"]}))
    return ref, dn.Model.load(str(path))


def window_firsts(block, P, tpf, keep, frames):
    """The first frame of the window predicting each frame: the rule of context_window.h,
    written out frame by frame as a test's own statement of it."""
    capacity = (block - P - (tpf - 1)) // tpf
    keep = min(keep, capacity) if keep > 0 else max(1, capacity - max(1, capacity // 4))
    first, firsts = 0, []
    for k in range(frames):
        if P + (k - first) * tpf + tpf - 1 > block:
            first = max(first, k - keep)
        firsts.append(first)
    return firsts


def reference_bits(ref, tok, ids, block, keep=0):
    """Bits of every token after the prefix, with the window rule of context_window.h."""
    P, tpf = tok.prefix_length, tok.tokens_per_frame
    frames = (len(ids) - P) // tpf
    bits = []
    for k, first in enumerate(window_firsts(block, P, tpf, keep, frames)):
        start = P + first * tpf
        context = list(ids[:P]) + list(ids[start : P + (k + 1) * tpf])
        x = torch.tensor(context)[None]
        with torch.no_grad():
            logp = ref(x[:, :-1]).log_softmax(-1)[0]
        n = len(context)
        for t in range(n - tpf, n):  # the tokens of frame k
            bits.append(-logp[t - 1, context[t]].item() / math.log(2))
    return np.array(bits)


def test_score_equals_pytorch_log_probs_within_one_window(pair):
    ref, model = pair
    tok = model.tokenizer
    clip = model.generate(4, seed=1)[0]
    conditions = {"genre": "tango"}
    report = model.score(clip, conditions)
    ids = tok.encode(clip, conditions)
    assert len(ids) <= model.block_size and report["window_slides"] == 0
    with torch.no_grad():
        logp = ref(torch.tensor(ids)[None]).log_softmax(-1)[0]
    expected = [
        -logp[t - 1, ids[t]].item() / math.log(2) for t in range(tok.prefix_length, len(ids))
    ]
    assert report["tokens"] == len(expected) == 4 * tok.tokens_per_frame
    assert np.allclose(report["token_bits"], expected, atol=1e-4)
    assert report["total_bits"] == pytest.approx(sum(expected), abs=1e-3)
    assert report["bits_per_frame"] == pytest.approx(sum(expected) / 4, abs=1e-3)
    assert report["bits_per_token"] == pytest.approx(sum(expected) / len(expected), abs=1e-5)


def test_per_joint_figures_add_up(pair):
    _, model = pair
    clip = model.generate(3, seed=2)[0]
    r = model.score(clip)
    per_joint = r["per_joint_bits_per_frame"]
    assert list(per_joint) == ["root"] + model.tokenizer.joints  # channel order
    assert sum(per_joint.values()) + r["separator_bits_per_frame"] == pytest.approx(
        r["bits_per_frame"], abs=1e-6
    )
    tpf = model.tokenizer.tokens_per_frame
    bits = r["token_bits"].reshape(3, tpf)
    knee = model.tokenizer.joint_channels("left_knee")
    assert per_joint["left_knee"] == pytest.approx(bits[:, knee].sum() / 3, abs=1e-6)


@pytest.mark.parametrize("keep", [0, 1, 2])
def test_score_across_sliding_windows_matches_the_reference(pair, keep):
    ref, model = pair
    tok = model.tokenizer
    clip = model.generate(14, seed=3)[0]
    report = model.score(clip, keep_frames=keep)
    assert report["window_slides"] > 0
    expected = reference_bits(ref, tok, tok.encode(clip, {}), model.block_size, keep)
    assert np.allclose(report["token_bits"], expected, atol=1e-4)


def test_the_window_rule_reaches_python_as_the_native_code_slides_it():
    """dancelm_native.ContextWindow (the PyTorch scorers' windows) gives each frame the
    window that window_firsts gives it, over many window shapes."""
    w = dn.ContextWindow(50, 5, 10)
    assert (w.max_whole_frames, w.keep_frames) == (3, 2)
    assert w.windows(8) == [(0, 0, 3), (2, 4, 5), (4, 6, 7)]
    for block, P, tpf, keep in [
        (b, p, t, k) for b in (9, 24, 50, 97) for p in (1, 5) for t in (1, 3, 10) for k in (0, 1, 3)
    ]:
        if (block - P - (tpf - 1)) // tpf < 1:
            with pytest.raises(ValueError, match="cannot hold"):
                dn.ContextWindow(block, P, tpf, keep)
            continue
        spans = dn.ContextWindow(block, P, tpf, keep).windows(30)
        per_frame = [first for first, k, kend in spans for _ in range(k, kend + 1)]
        assert per_frame == window_firsts(block, P, tpf, keep, 30), (block, P, tpf, keep)


def test_conditioning_matters_and_unknown_values_are_errors(pair):
    _, model = pair
    clip = model.generate(2, seed=4)[0]
    a = model.score(clip, {"genre": "salsa"})["total_bits"]
    b = model.score(clip, {"genre": "tango"})["total_bits"]
    assert a != b
    with pytest.raises(ValueError, match="waltz.*salsa"):
        model.score(clip, {"genre": "waltz"})
