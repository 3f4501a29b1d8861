"""The named model sizes (train.py, make_model.py and bench_train.py --config): the flat GPT's
(model.py) and the frame-level model's (frame_model.py). Plain data, without torch, so that a
command parses its options (and checks its outputs) before the slow imports.
"""

from __future__ import annotations

# Named sizes (vocab_size comes from the tokenizer). At 44 tokens per frame (13 joints and
# the root channels) tiny holds 5 frames, demo 23 frames, paper 46 frames.
CONFIGS: dict[str, dict] = {
    # For tests: about 0.13M parameters.
    "tiny": dict(block_size=256, n_layer=2, n_head=4, n_embd=64),
    # Ships in the add-on: about 5M parameters.
    "demo": dict(block_size=1024, n_layer=6, n_head=8, n_embd=256),
    # The paper's size: about 26M parameters.
    "paper": dict(block_size=2048, n_layer=8, n_head=8, n_embd=512),
}


# Named sizes beside the flat ones (CONFIGS); the tokenizer sets vocab_size,
# channels, bins and prefix.
FRAME_CONFIGS: dict[str, dict] = {
    # For tests: about 0.1M parameters.
    "frame-tiny": dict(
        block_frames=32,
        n_layer=2,
        n_head=4,
        n_embd=64,
        bin_embd=4,
        dec_layer=1,
        dec_head=2,
        dec_embd=32,
        mixtures=2,
    ),
    # Ships in the add-on: about the flat demo's parameter count (5M). One decoder layer:
    # on a CPU budget it trains 1.6x the steps of two and reached a lower validation
    # bits/frame in the same 12 minutes (docs/MODEL_CARD.md).
    "frame-demo": dict(
        block_frames=256,
        n_layer=6,
        n_head=8,
        n_embd=256,
        bin_embd=16,
        dec_layer=1,
        dec_head=4,
        dec_embd=128,
    ),
    # The paper's size: about 26M parameters.
    "frame-paper": dict(
        block_frames=512,
        n_layer=8,
        n_head=8,
        n_embd=512,
        bin_embd=24,
        dec_layer=2,
        dec_head=4,
        dec_embd=256,
    ),
}
