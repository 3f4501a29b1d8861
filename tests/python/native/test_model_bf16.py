"""The bf16 weights option (Model.load(path, weights="bf16"); fp32 stays the default and
the reference). The matrices and the tied embedding are rounded to bf16 and everything
else is computed in fp32, so the logits must equal, to the fp32 parity tolerance of 1e-4,
the PyTorch reference run with those same weights rounded to bf16; against the unrounded
fp32 reference they differ by the rounding of the weights (documented bound below)."""

import numpy as np
import pytest
import torch
from model_testing import write_spread_model

import dancelm_native as dn

TOLERANCE = 1e-4
# Relative to the largest logit: bf16 keeps 8 significant bits (relative rounding 2^-9);
# measured 0.3% on these models (max abs 0.08-0.15 on logits up to 50), bounded at 2%.
BF16_VS_FP32_RELATIVE = 0.02

ROUNDED = (
    "attn.c_attn.weight",
    "attn.c_proj.weight",
    "mlp.c_fc.weight",
    "mlp.c_proj.weight",
    "wte.weight",
)


@pytest.fixture(
    scope="module", params=[("tiny", 0), ("demo", 1)], ids=lambda p: f"{p[0]}-seed{p[1]}"
)
def models(request, tmp_path_factory):
    config, seed = request.param
    path = tmp_path_factory.mktemp("bf16") / f"{config}.safetensors"
    ref = write_spread_model(path, config, seed)
    rounded = write_spread_model(tmp_path_factory.mktemp("bf16r") / "r.safetensors", config, seed)
    with torch.no_grad():
        for name, p in rounded.named_parameters():
            if name.endswith(ROUNDED):
                p.copy_(p.to(torch.bfloat16).to(torch.float32))
    return ref, rounded, dn.Model.load(str(path), weights="bf16"), seed


def ids_for(model, batch, length, seed):
    g = torch.Generator().manual_seed(200 + seed)
    return torch.randint(0, model.vocab_size, (batch, length), generator=g)


def test_bf16_equals_pytorch_on_rounded_weights(models):
    ref, rounded, native, seed = models
    length = min(native.block_size, 200)
    ids = ids_for(native, 2, length, seed)
    with torch.no_grad():
        expected = rounded(ids).numpy()
        fp32 = ref(ids).numpy()
    got = native.decoder(2).feed(ids.numpy().astype(np.int32))
    assert np.abs(got - expected).max() <= TOLERANCE
    # ...and the rounding is really there: not the fp32 logits, but close to them.
    diff = np.abs(got - fp32).max()
    assert TOLERANCE < diff <= BF16_VS_FP32_RELATIVE * np.abs(fp32).max()


def test_bf16_incremental_decoding_equals_its_prefill(models):
    _, rounded, native, seed = models
    ids = ids_for(native, 2, 60, seed).numpy().astype(np.int32)
    full = native.decoder(2).feed(ids)
    dec = native.decoder(2)
    steps = [dec.feed(ids[:, :10])] + [dec.feed(ids[:, i : i + 1]) for i in range(10, 60)]
    assert np.array_equal(np.concatenate(steps, 1), full)


def test_weights_option_is_checked_and_reported(models):
    ref, _, native, _ = models
    assert native.info()["weights"] == "bf16"
    assert native.step_weight_bytes < 0.6 * 4 * native.parameters
    with pytest.raises(ValueError, match="fp32"):
        dn.Model.load(native.path, weights="int8")
    assert dn.Model.load(native.path).info()["weights"] == "fp32"
