"""The native frame-level model against the PyTorch reference on the same weights: the
temporal outputs and every channel's distribution over the bins agree for batched prefill
and for decoding position by position, tiny, demo and paper sizes, several seeds, with
canonical and controlled-first channel orders, float32 and float16 files, and with the
format version 3 options (conditions on every frame, beat inputs, contact channels with and
without their own head).

Tolerance: 1e-4 (max abs) on log-probabilities above -20 (the bins sampling and scoring
meet); in the far tails, where log-probabilities reach the hundreds and float32 network
outputs alone move them by more than 1e-4, 1e-5 relative. The reference runs in float64
on the file's weights, so the differences are the native code's own."""

import json

import numpy as np
import pytest
import torch
from frame_model_testing import history_of, smooth_bins, write_spread_frame_model
from model_testing import spec_json

import dancelm_native as dn
from dancelm_tools.frame_model import beat_features, controlled_first_order

NEW = dict(frame_conditions=True, beat_inputs=True, contact_head=True)
CONDITIONS = {"genre": ["salsa", "krump"], "dancer": ["ann", "bob", "cy"]}
CASES = [
    ("frame-tiny", 3, {"contacts": True, **NEW}),
    ("frame-tiny", 4, {"contacts": True, "softmax": True, "beat_inputs": True}),
    ("frame-demo", 3, {"contacts": True, **NEW}),
    ("frame-tiny", 0, {}),
    ("frame-tiny", 1, {"softmax": True}),
    ("frame-tiny", 2, {"mixtures": 0, "softmax": True, "linear_frames": 0}),
    ("frame-demo", 0, {}),
    ("frame-demo", 1, {}),
    ("frame-demo", 2, {"softmax": True}),
    ("frame-paper", 0, {}),
]


@pytest.fixture(
    scope="module",
    params=CASES,
    ids=lambda p: (
        f"{p[0]}-seed{p[1]}" + ("-" + "-".join(f"{k}{v}" for k, v in p[2].items()) if p[2] else "")
    ),
)
def pair(request, tmp_path_factory):
    config, seed, overrides = request.param
    overrides = dict(overrides)
    tokenizer = None
    if overrides.pop("contacts", False):  # spec version 2, with conditions to embed
        spec = json.loads(dn.default_spec_json("floor", True))
        spec["conditions"] = json.loads(spec_json(CONDITIONS))["conditions"]
        tokenizer = json.dumps(spec)
    path = tmp_path_factory.mktemp("frame-parity") / f"{config}-{seed}.safetensors"
    ref = write_spread_frame_model(path, config, seed, tokenizer, **overrides)
    return ref.double(), dn.Model.load(str(path)), seed


def conditions_of(tok):
    """Conditions of the tokenizer's vocabulary, so that frame conditions are not all none."""
    return {g: v[-1] for g, v in tok.conditions.items()}


def window_inputs(native, cfg, frames, seed, batch=1):
    """(prefix, bins, beats) of a window: smooth bins, contact channels on their two bins,
    a prefix with conditions, beat features at 117 BPM (None without beat inputs)."""
    tok = native.tokenizer
    bins = smooth_bins(frames, cfg.channels, cfg.bins, seed, batch)
    if tok.contact_channels:
        rng = np.random.default_rng(seed)
        bins[..., :2] = np.where(rng.random(bins[..., :2].shape) < 0.4, 0, cfg.bins - 1)
    prefix = np.asarray([tok.prefix(conditions_of(tok))] * batch)
    beats = None
    if cfg.beat_inputs:
        phase = (np.arange(frames) * 117.0 / 60.0 / tok.fps + 0.3) % 1.0
        beats = beat_features(np.full((batch, frames), 117.0), np.tile(phase, (batch, 1)))
        beats = beats.numpy()
    return prefix, bins, beats


def reference(ref, prefix, bins, order, beats=None):
    with torch.no_grad():
        return ref(
            torch.as_tensor(prefix),
            torch.as_tensor(bins),
            torch.as_tensor(order)[None].expand(len(bins), -1),
            all_bins=True,
            beats=None if beats is None else torch.as_tensor(beats).double(),
        ).numpy()


def assert_log_probs_close(got, want):
    impossible = np.isneginf(want)  # bins the grammar rules out (a contact channel's inner)
    assert np.array_equal(np.isneginf(got), impossible)
    diff = np.abs(np.where(impossible, 0.0, got) - np.where(impossible, 0.0, want))
    near = want > -20.0
    assert near.mean() > 0.01  # the check covers real probability mass
    assert diff[near].max() <= 1e-4
    far = ~near & ~impossible
    if far.any():
        assert (diff[far] / np.abs(want[far])).max() <= 1e-5


def native_rows(native, prefix, bins, threads=0, beats=None):
    """ctx of every frame of one window, by prefill: row f predicts frame f."""
    dec = native.frame_decoder(1)
    if threads:
        dec.set_threads(threads)
    ctx0 = dec.feed_prefix(prefix, None if beats is None else beats[:, 0])
    ctx = (
        dec.feed_frames(bins[:, :-1], None if beats is None else beats[:, 1:])
        if bins.shape[1] > 1
        else np.zeros((1, 0, ctx0.shape[1]))
    )
    return np.concatenate([ctx0[:, None], ctx], axis=1)[0]


def test_distributions_are_not_trivial(pair):
    ref, native, seed = pair
    cfg = ref.config
    bins = smooth_bins(12, cfg.channels, cfg.bins, seed)
    prefix = np.asarray([native.tokenizer.prefix({})])
    lp = reference(ref, prefix, bins, list(range(cfg.channels)))
    best = lp.max(-1)
    assert np.median(best) > np.log(0.05)  # peaked, not uniform (log 1/256 = -5.5)
    assert np.median(best) < np.log(0.999)  # and not degenerate


@pytest.mark.parametrize("ordering", ["canonical", "controlled-first"])
def test_decoding_matches_pytorch(pair, ordering):
    ref, native, seed = pair
    cfg = ref.config
    tok = native.tokenizer
    F = min(cfg.block_frames, 20)
    prefix, bins, beats = window_inputs(native, cfg, F, 10 + seed)
    order = (
        list(range(cfg.channels))
        if ordering == "canonical"
        else controlled_first_order(
            cfg.channels,
            tok.joint_channels("left_elbow") + tok.joint_channels("right_shoulder") + [0, 1, 2, 3],
        )
    )
    want = reference(ref, prefix, bins, order, beats)[0]  # (F, C, bins)
    ctx = native_rows(native, prefix, bins, beats=beats)
    hist, has = history_of(bins[0], cfg.linear_frames)
    dec = native.frame_decoder(1)
    steps = dec.decode_steps(ctx, hist if cfg.linear_frames else None, has, order, bins[0])
    assert_log_probs_close(steps, want)
    # The scoring path (every position at once) gives the same numbers: to 1e-6, as the
    # sampler's per-bin kernel takes the bounded transcendental terms (log(1 + e^-|x|) and
    # the log of the mixture's sum) in float, where scoring one bin stays in double.
    scored = dec.score_rows(ctx, hist if cfg.linear_frames else None, has, order, bins[0])
    picked = np.take_along_axis(steps, bins[0][..., None], -1)[..., 0]
    assert np.abs(scored - picked).max() <= 1e-6


def test_temporal_prefill_equals_steps(pair):
    ref, native, seed = pair
    cfg = ref.config
    prefix, bins, beats = window_inputs(native, cfg, 10, 20 + seed, batch=2)
    bins = bins[:, :9]
    first = None if beats is None else beats[:, 0]
    dec = native.frame_decoder(2)
    dec.feed_prefix(prefix, first)
    batched = dec.feed_frames(bins, None if beats is None else beats[:, 1:])
    dec.reset()
    dec.feed_prefix(prefix, first)
    stepped = np.concatenate(
        [
            dec.feed_frames(bins[:, i : i + 1], None if beats is None else beats[:, i + 1 : i + 2])
            for i in range(9)
        ],
        axis=1,
    )
    assert np.array_equal(batched, stepped)  # bit-identical, as the flat model's prefill
    with torch.no_grad():
        x = ref.temporal_inputs(
            torch.as_tensor(prefix),
            torch.as_tensor(bins),
            beats=None if beats is None else torch.as_tensor(beats).double(),
        )
        for block in ref.temporal.h:
            x = block(x)
        want = ref.temporal.ln_f(x)[:, cfg.prefix :].numpy()
    assert np.abs(batched - want).max() <= 1e-4


def test_results_do_not_depend_on_threads(pair):
    ref, native, seed = pair
    cfg = ref.config
    bins = smooth_bins(6, cfg.channels, cfg.bins, 30 + seed)
    prefix = np.asarray([native.tokenizer.prefix({})])
    a = native_rows(native, prefix, bins, threads=1)
    b = native_rows(native, prefix, bins, threads=2)
    assert np.array_equal(a, b)
