"""A randomly initialised (untrained) dancelm model file, for tests and benchmarks: the logic
behind scripts/make_model.py. make_model() writes one and returns the PyTorch model.

The round's format options (docs/FORMAT.md): a default tokenizer spec of version 2
(root_height "floor", contact channels) and the frame-level model's format 3 options
(frame_conditions, beat_inputs, contact_head) with a recommended guidance; NEW_FORMAT holds
all of them, as `make_model.py --new-format` writes them."""

from __future__ import annotations

import datetime

import torch

from dancelm_tools.frame_model import FRAME_CONFIGS, FrameLM, frame_config_for
from dancelm_tools.model import GPT, config_for
from dancelm_tools.model_file import write_model_file

# Every option of tokenizer spec version 2 and model file format version 3.
NEW_FORMAT = dict(
    root_height="floor",
    contact_channels=True,
    frame_conditions=True,
    beat_inputs=True,
    contact_head=True,
)


def make_model(
    config: str,
    seed: int,
    out: str,
    tokenizer_json: str | None = None,
    dtype: str = "float32",
    root_height: str = "absolute",
    contact_channels: bool = False,
    guidance: float | None = None,
    **overrides,
):
    """Writes a random model to `out`. Without tokenizer_json the default spec with
    root_height and contact_channels; overrides set config fields (frame_conditions=True,
    ...); guidance: the file's sampling_defaults.guidance (None: no sampling_defaults)."""
    import dancelm_native

    if tokenizer_json is None:
        tokenizer_json = dancelm_native.default_spec_json(root_height, contact_channels)
    tok = dancelm_native.Tokenizer(tokenizer_json)
    torch.manual_seed(seed)
    if config in FRAME_CONFIGS:
        model = FrameLM(
            frame_config_for(
                config, tok.vocab_size, tok.channels, tok.bins, tok.prefix_length, **overrides
            ),
            contact_channels=2 if tok.contact_channels else 0,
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
    defaults = None if guidance is None else {"guidance": guidance}
    write_model_file(
        out, model, tokenizer_json, provenance, dtype=dtype, sampling_defaults=defaults
    )
    return model
