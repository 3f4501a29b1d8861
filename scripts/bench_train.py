"""Measures training-step speed on this machine for the options train.py offers.

    bench_train.py --config demo [--batch 8] [--steps 6] [--threads N] [--json]

Runs a few optimizer steps of the model on random tokens for each setting: eager fp32,
eager bf16 autocast, torch.compile fp32, torch.compile bf16; reports tokens/s (after
warm-up, so compile time is reported separately). Run it under
`LD_PRELOAD=/usr/lib/x86_64-linux-gnu/libjemalloc.so.2` to measure the allocator too.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

import torch

from model import CONFIGS, GPT, config_for


def measure(config: str, batch: int, steps: int, compile_: bool, bf16: bool,
            vocab: int = 300) -> dict:
    torch.manual_seed(0)
    model = GPT(config_for(config, vocab, dropout=0.1))
    opt = torch.optim.AdamW(model.parameters(), lr=1e-4)
    fwd = torch.compile(model) if compile_ else model
    T = model.config.block_size
    x = torch.randint(0, vocab, (batch, T))
    y = torch.randint(0, vocab, (batch, T))
    ctx = torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16)

    def step():
        with ctx:
            _, loss = fwd(x, y)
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
    return {"config": config, "compile": compile_, "bf16": bf16, "batch": batch,
            "first_step_s": round(first, 2), "step_s": round(per_step, 3),
            "tokens_per_s": round(batch * T / per_step), "threads": torch.get_num_threads(),
            "allocator": "jemalloc" if "jemalloc" in os.environ.get("LD_PRELOAD", "") else "default"}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", choices=sorted(CONFIGS), default="demo")
    p.add_argument("--batch", type=int, default=8)
    p.add_argument("--steps", type=int, default=6)
    p.add_argument("--threads", type=int, default=0)
    p.add_argument("--settings", default="eager,eager-bf16,compile,compile-bf16")
    args = p.parse_args(argv)
    torch.set_num_threads(args.threads or os.cpu_count() or 1)
    for setting in args.settings.split(","):
        r = measure(args.config, args.batch, args.steps, setting.startswith("compile"),
                    setting.endswith("bf16"))
        print(json.dumps(r), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
