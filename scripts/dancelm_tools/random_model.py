"""A randomly initialised (untrained) dancelm model file, for tests and benchmarks: the logic
behind scripts/make_model.py. make_model() writes one and returns the PyTorch model."""

from __future__ import annotations

import datetime

import torch

from dancelm_tools.frame_model import FRAME_CONFIGS, FrameLM, frame_config_for
from dancelm_tools.model import GPT, config_for
from dancelm_tools.model_file import write_model_file


def make_model(
    config: str,
    seed: int,
    out: str,
    tokenizer_json: str | None = None,
    dtype: str = "float32",
    **overrides,
):
    import dancelm_native

    if tokenizer_json is None:
        tokenizer_json = dancelm_native.default_spec_json()
    tok = dancelm_native.Tokenizer(tokenizer_json)
    torch.manual_seed(seed)
    if config in FRAME_CONFIGS:
        model = FrameLM(
            frame_config_for(
                config, tok.vocab_size, tok.channels, tok.bins, tok.prefix_length, **overrides
            )
        )
    else:
        model = GPT(config_for(config, tok.vocab_size, **overrides))
    provenance = {
        "kind": "random initialisation (untrained)",
        "config": config,
        "seed": seed,
        "steps": 0,
        "data": None,
        "bits_per_frame": None,
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "writer": "scripts/make_model.py",
    }
    write_model_file(out, model, tokenizer_json, provenance, dtype=dtype)
    return model
