"""Helpers for the frame-model tests: model files with weights spread out enough that the
distributions are far from uniform and the network's outputs reach realistic magnitudes
(a fresh initialisation starts at the linear predictor with zero network outputs, which
would make a parity check meaningless), smooth random frames, and the reference
computations the native code must match."""

from __future__ import annotations

import math

import numpy as np
import torch
from model_testing import spec_json

import dancelm_native as dn
from dancelm_tools.frame_model import FrameLM, frame_config_for
from dancelm_tools.model_file import write_model_file


def spread_frame_model(
    config: str, seed: int, tokenizer_json: str | None = None, **overrides
) -> FrameLM:
    tokenizer_json = tokenizer_json or spec_json()
    tok = dn.Tokenizer(tokenizer_json)
    cfg = frame_config_for(
        config, tok.vocab_size, tok.channels, tok.bins, tok.prefix_length, **overrides
    )
    g = torch.Generator().manual_seed(seed)
    model = FrameLM(cfg, contact_channels=2 if tok.contact_channels else 0)
    C = cfg.channels
    with torch.no_grad():
        for name, p in model.named_parameters():
            noise = torch.randn(p.shape, generator=g)
            if name == "loc_hist":
                p.copy_(0.02 * noise)
                p[:, :C] += torch.eye(C)  # about the previous value, as a fitted path
            elif name == "loc_intra":
                p.copy_(0.05 * noise)
            elif name == "loc_bias":
                p.copy_(0.01 * noise)
            elif name == "log_scale":
                p.copy_(math.log(2.0) + 0.5 * noise)
            elif "ln" in name and name.endswith("weight"):
                p.copy_(1.0 + 0.2 * noise)
            elif name.endswith("bias") or name == "dec_start":
                p.copy_(0.1 * noise)
            elif p.dim() == 2 and (
                "wte" in name
                or "wpe" in name
                or "emb" in name
                or name.startswith("decoder.")
                and "h." not in name
                and "ctx_in" not in name
            ):
                p.copy_(0.5 * noise)  # embeddings
            else:  # Linear weights: unit gain, so activations stay O(1) through the depth
                p.copy_(noise / math.sqrt(p.shape[1]))
        if cfg.softmax:
            model.head_logits.weight.mul_(3.0)
    model.eval()
    return model


def write_spread_frame_model(
    path,
    config: str,
    seed: int,
    tokenizer_json: str | None = None,
    dtype: str = "float32",
    **overrides,
) -> FrameLM:
    tokenizer_json = tokenizer_json or spec_json()
    model = spread_frame_model(config, seed, tokenizer_json, **overrides)
    write_model_file(str(path), model, tokenizer_json, {"kind": "test", "seed": seed}, dtype=dtype)
    if dtype == "float16":  # the reference holds the weights the file holds
        with torch.no_grad():
            for p in model.parameters():
                p.copy_(p.half().float())
    return model


def smooth_bins(frames: int, channels: int, bins: int, seed: int, batch: int = 1) -> np.ndarray:
    """(batch, frames, channels) bins of random walks: neighbouring frames alike, as motion."""
    rng = np.random.default_rng(seed)
    start = rng.integers(bins // 4, 3 * bins // 4, size=(batch, 1, channels))
    steps = rng.integers(-3, 4, size=(batch, frames, channels)).cumsum(axis=1)
    return np.clip(start + steps, 0, bins - 1).astype(np.int64)


def history_of(bins: np.ndarray, A: int) -> tuple[np.ndarray, list[bool]]:
    """The linear path's inputs of every frame of one window (frames, channels): frames
    f-1 .. f-A (the window's first standing in), and whether a frame has any history."""
    F, C = bins.shape
    hist = np.zeros((F, max(A, 1), C), dtype=np.int64)
    for f in range(1, F):
        for a in range(A):
            hist[f, a] = bins[max(0, f - 1 - a)]
    return hist[:, :A] if A else hist[:, :0], [f > 0 for f in range(F)]
