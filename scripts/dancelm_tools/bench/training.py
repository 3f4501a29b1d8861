"""Training-step speed on this machine (tokens/s, frames/s, model FLOPs utilisation): the
logic behind scripts/bench_train.py, whose help says how the FLOPs and the matrix-product
rate are counted. measure() times one setting; run() prints every setting's figures.
"""

from __future__ import annotations

import json
import os
import time

import torch

from dancelm_tools.frame_model import FRAME_CONFIGS, FrameLM, frame_config_for
from dancelm_tools.model import GPT, config_for

VOCAB, CHANNELS, BINS, PREFIX = 272, 43, 256, 5  # the default tokenizer's sizes


def matmul_rate(threads: int, n: int = 1024, repeats: int = 5) -> float:
    """FLOP/s of the best of several n x n fp32 matrix products on `threads` threads."""
    torch.set_num_threads(threads)
    a, b = torch.randn(n, n), torch.randn(n, n)
    a @ b
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        a @ b
        best = min(best, time.perf_counter() - t)
    return 2 * n**3 / best


def gpt_flops_per_token(model: GPT) -> float:
    c = model.config
    n = model.num_params() - c.block_size * c.n_embd  # position table: no multiplies
    return 6 * n + 12 * c.n_layer * c.n_embd * c.block_size / 2  # causal: half attended


def frame_flops_per_frame(model: FrameLM) -> float:
    c = model.config
    D, d, C = c.n_embd, c.dec_embd, c.channels
    temporal = c.n_layer * 12 * D * D + C * c.bin_embd * D + C * D
    decoder = c.dec_layer * 12 * d * d + D * d / C  # ctx_in once a frame
    head = d * (3 * c.mixtures + (c.bins if c.softmax else 0))
    attention = 12 * (c.n_layer * D * c.block_frames / 2 + c.dec_layer * d * C / 2 * C)
    return 6 * (temporal + C * (decoder + head)) + attention


def measure(
    config: str, batch: int, steps: int, compile_: bool, bf16: bool, overrides: dict
) -> dict:
    torch.manual_seed(0)
    if config in FRAME_CONFIGS:
        model = FrameLM(frame_config_for(config, VOCAB, CHANNELS, BINS, PREFIX, **overrides))
        F = model.config.block_frames
        prefix = torch.randint(BINS, VOCAB, (batch, PREFIX))
        bins = torch.randint(0, BINS, (batch, F, CHANNELS))
        valid = torch.ones(batch, F)
        order = torch.arange(CHANNELS).expand(batch, CHANNELS)

        def loss_of(fwd):
            return -(fwd(prefix, bins, order).sum(-1) * valid).mean()

        frames, tokens = batch * F, batch * F * (CHANNELS + 1)
        flops = frame_flops_per_frame(model) * frames
    else:
        model = GPT(config_for(config, VOCAB, dropout=0.0, **overrides))
        T = model.config.block_size
        x = torch.randint(0, VOCAB, (batch, T))
        y = torch.randint(0, VOCAB, (batch, T))

        def loss_of(fwd):
            return fwd(x, y)[1]

        tokens = batch * T
        frames = tokens / (CHANNELS + 1)
        flops = gpt_flops_per_token(model) * tokens
    opt = torch.optim.AdamW(model.parameters(), lr=1e-4)
    fwd = torch.compile(model) if compile_ else model
    ctx = torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16)

    def step():
        with ctx:
            loss = loss_of(fwd)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
        opt.step()

    t0 = time.time()
    step()  # warm-up (compilation happens here)
    first = time.time() - t0
    t0 = time.time()
    for _ in range(steps):
        step()
    per_step = (time.time() - t0) / steps
    return {
        "config": config,
        "architecture": "frame" if config in FRAME_CONFIGS else "gpt",
        "parameters": model.num_params(),
        "compile": compile_,
        "bf16": bf16,
        "batch": batch,
        "first_step_s": round(first, 2),
        "step_s": round(per_step, 3),
        "tokens_per_s": round(tokens / per_step),
        "frames_per_s": round(frames / per_step, 1),
        "model_gflop_per_s": round(flops / per_step / 1e9, 2),
        "threads": torch.get_num_threads(),
        "allocator": "jemalloc" if "jemalloc" in os.environ.get("LD_PRELOAD", "") else "default",
    }


def run(args) -> int:
    """Every setting of args.settings; prints a JSON line each."""
    from dancelm_tools.frame_model import FrameConfig
    from dancelm_tools.model import GPTConfig
    from dancelm_tools.training import config_settings

    threads = args.threads or os.cpu_count() or 1
    overrides = config_settings(
        args.set, FrameConfig if args.config in FRAME_CONFIGS else GPTConfig
    )
    rate = matmul_rate(threads)
    for setting in args.settings.split(","):
        torch.set_num_threads(threads)
        r = measure(
            args.config,
            args.batch,
            args.steps,
            setting.startswith("compile"),
            setting.endswith("bf16"),
            overrides,
        )
        r["matmul_gflop_per_s"] = round(rate / 1e9, 1)
        r["mfu"] = round(r["model_gflop_per_s"] * 1e9 / rate, 3)
        print(json.dumps(r), flush=True)
    return 0
