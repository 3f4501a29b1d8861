"""The native transformer against the PyTorch reference on the same weights: logits agree
to 1e-4 (max abs) for full prefill and for incremental decoding, tiny and demo, 3 seeds."""

import numpy as np
import pytest
import torch
from model_testing import write_spread_model

import dancelm_native as dn

TOLERANCE = 1e-4


@pytest.fixture(
    scope="module",
    params=[("tiny", 0), ("tiny", 1), ("tiny", 2), ("demo", 0), ("demo", 1), ("demo", 2)],
    ids=lambda p: f"{p[0]}-seed{p[1]}",
)
def pair(request, tmp_path_factory):
    config, seed = request.param
    path = tmp_path_factory.mktemp("parity") / f"{config}-{seed}.safetensors"
    ref = write_spread_model(path, config, seed)
    return ref, dn.Model.load(str(path)), seed


def ids_for(model, batch, length, seed):
    g = torch.Generator().manual_seed(100 + seed)
    return torch.randint(0, model.vocab_size, (batch, length), generator=g)


def test_logits_are_not_trivially_small(pair):
    ref, native, seed = pair
    ids = ids_for(native, 1, 64, seed)
    with torch.no_grad():
        logits = ref(ids)
    assert logits.abs().max() > 3.0  # a meaningful scale for the 1e-4 check


def test_full_prefill_matches_pytorch(pair):
    ref, native, seed = pair
    length = min(native.block_size, 300)
    ids = ids_for(native, 2, length, seed)
    with torch.no_grad():
        expected = ref(ids).numpy()
    got = native.decoder(2).feed(ids.numpy().astype(np.int32))
    assert got.shape == expected.shape
    assert np.abs(got - expected).max() <= TOLERANCE


def test_incremental_decoding_matches_pytorch(pair):
    ref, native, seed = pair
    length = min(native.block_size, 160)
    ids = ids_for(native, 2, length, seed)
    with torch.no_grad():
        expected = ref(ids).numpy()
    dec = native.decoder(2)
    pieces, pos = [], 0
    # A prefill, then single tokens, then a run of known tokens, then single tokens again.
    for step in [40] + [1] * 30 + [50] + [1] * (length - 120):
        pieces.append(dec.feed(ids[:, pos : pos + step].numpy().astype(np.int32)))
        pos += step
    assert pos == length and dec.length == length
    got = np.concatenate(pieces, axis=1)
    assert np.abs(got - expected).max() <= TOLERANCE


def test_pytorch_cached_path_matches_its_full_forward(pair):
    ref, native, seed = pair
    ids = ids_for(native, 2, 90, seed)
    with torch.no_grad():
        expected = ref(ids)
        cache = ref.new_cache(2)
        got = torch.cat(
            [ref.forward_cached(ids[:, :30], cache)]
            + [ref.forward_cached(ids[:, i : i + 1], cache) for i in range(30, 90)],
            1,
        )
    assert (got - expected).abs().max() <= TOLERANCE


def test_window_overflow_and_bad_ids_are_errors(pair):
    _, native, _ = pair
    dec = native.decoder(1)
    with pytest.raises(ValueError, match="window"):
        dec.feed(np.zeros((1, native.block_size + 1), dtype=np.int32))
    with pytest.raises(ValueError, match="vocabulary"):
        dec.feed(np.full((1, 1), native.vocab_size, dtype=np.int32))
