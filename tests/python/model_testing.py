"""Helpers for the model tests: model files with weights spread out enough that logits
reach realistic magnitudes (a fresh GPT-2 initialisation gives logits near zero, which
would make a 1e-4 parity check meaningless), and tokenizer specs with conditioning values."""

from __future__ import annotations

import json
import math

import torch

import dancelm_native as dn
from dancelm_tools.model import GPT, config_for
from dancelm_tools.model_file import write_model_file


def spec_json(conditions: dict | None = None) -> str:
    spec = json.loads(dn.default_spec_json())
    for group, values in (conditions or {}).items():
        spec["conditions"][group] = ["none"] + list(values)
    return json.dumps(spec)


def spread_model(config: str, seed: int, tokenizer_json: str | None = None, **overrides) -> GPT:
    tokenizer_json = tokenizer_json or spec_json()
    vocab = dn.Tokenizer(tokenizer_json).vocab_size
    g = torch.Generator().manual_seed(seed)
    model = GPT(config_for(config, vocab, **overrides))
    with torch.no_grad():
        for name, p in model.named_parameters():
            noise = torch.randn(p.shape, generator=g)
            if "ln" in name and name.endswith("weight"):
                p.copy_(1.0 + 0.2 * noise)
            elif name.endswith("bias"):
                p.copy_(0.1 * noise)
            elif name.endswith(("wte.weight", "wpe.weight")):
                p.copy_(0.5 * noise)
            else:  # Linear weights: unit gain, so activations stay O(1) through the depth
                p.copy_(noise / math.sqrt(p.shape[1]))
    model.eval()
    return model


def write_spread_model(
    path, config: str, seed: int, tokenizer_json: str | None = None, **overrides
) -> GPT:
    tokenizer_json = tokenizer_json or spec_json()
    model = spread_model(config, seed, tokenizer_json, **overrides)
    write_model_file(str(path), model, tokenizer_json, {"kind": "test", "seed": seed})
    return model
