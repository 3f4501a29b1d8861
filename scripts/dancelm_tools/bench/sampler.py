"""The native sampler against the PyTorch reference decoding (KV cache), on the same weights
and threads: the logic behind scripts/bench_sampler.py, whose help says what it measures.
worker() measures one case (in its own process); run() drives them and prints the figures;
reference_decoding() is the PyTorch side's token loop, drawing with the native sampler.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import time

from dancelm_tools.bench.process import peak_rss_bytes, rss_bytes, run_worker, timed


def copy_bandwidth(megabytes: int = 512, repeats: int = 5) -> float:
    """Bytes moved per second (read + write) by the best of several large numpy copies."""
    import numpy as np

    a = np.ones(megabytes * 1024 * 1024 // 4, dtype=np.float32)
    b = np.empty_like(a)
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        np.copyto(b, a)
        best = min(best, time.perf_counter() - t)
    return 2 * a.nbytes / best


def reference_decoding(model, prefix, frames, channels, bins, sep_id, batch, seed=0):
    """The PyTorch reference decoding: the network's own KV cache (no window sliding),
    `frames` frames of `channels` bin tokens each followed by SEP after `prefix`, for `batch`
    sequences at once. Each token is drawn by the native sampler (dancelm_native.Sampler at
    the default settings, variation v on the stream Model.generate gives it), so only the
    network differs from the native side. Returns (batch, frames * (channels + 1)) ids."""
    import numpy as np
    import torch

    import dancelm_native as dn

    samplers = [dn.Sampler(seed, v) for v in range(batch)]
    cache = model.new_cache(batch)
    pending = torch.tensor([prefix] * batch)
    out = []
    with torch.no_grad():
        for _ in range(frames):
            for _ in range(channels):
                logits = model.forward_cached(pending, cache)[:, -1].float().numpy()
                pending = torch.tensor(
                    [[s.sample(row, 0, bins)] for s, row in zip(samplers, logits)]
                )
                out.append(pending)
            sep = torch.full((batch, 1), sep_id)
            out.append(sep)
            pending = torch.cat([pending, sep], 1)  # SEP is known: fed with the next step
    return np.asarray(torch.cat(out, 1))


def worker(args) -> dict:
    """One implementation at one batch size: sampling then prefill. Runs in its own process."""
    import numpy as np

    threads = args.threads
    if args.impl == "pytorch":
        import torch

        torch.set_num_threads(threads)
        import dancelm_native as dn
        from dancelm_tools.model_file import read_model_file

        base = rss_bytes()
        model, meta = read_model_file(args.model)
        tok = dn.Tokenizer(meta["tokenizer"])
        cfg = model.config
        prefix = list(tok.prefix({}))

        def sample():
            reference_decoding(
                model, prefix, args.frames, tok.channels, tok.bins, tok.sep_id, args.batch
            )

        def prefill(ids):
            with torch.no_grad():
                model.forward_cached(torch.from_numpy(ids).long(), model.new_cache(args.batch))
    else:
        import dancelm_native as dn

        base = rss_bytes()
        model = dn.Model.load(args.model, weights="bf16" if args.impl == "native-bf16" else "fp32")
        tok = model.tokenizer

        class Cfg:
            block_size = model.block_size
            vocab_size = model.vocab_size

        cfg = Cfg

        def sample():
            model.generate(args.frames, variations=args.batch, seed=0, threads=threads)

        def prefill(ids):
            d = model.decoder(args.batch)
            d.set_threads(threads)
            d.feed(ids)

    tpf = tok.tokens_per_frame
    prefill_len = min(cfg.block_size, args.prefill_tokens)
    ids = np.random.default_rng(0).integers(0, tok.bins, (args.batch, prefill_len)).astype(np.int32)
    sample_frames_warm = args.frames
    args.frames = 1
    sample()  # warm-up: first-touch allocations, thread pools
    args.frames = sample_frames_warm

    sample_s, sample_cpu_s = timed(sample, args.repeats)
    prefill(ids[:, :64])
    prefill_s, prefill_cpu_s = timed(prefill, args.repeats, ids)
    sampled_tokens = args.frames * tpf * args.batch
    return {
        "sample_tokens_per_s": sampled_tokens / sample_s,
        "sample_frames_per_s": args.frames * args.batch / sample_s,
        "sample_steps_per_s": args.frames * tok.channels / sample_s,  # model calls per second
        "cpu_sample_tokens_per_s": sampled_tokens / sample_cpu_s,
        "cpu_sample_steps_per_s": args.frames * tok.channels / sample_cpu_s,
        "cpu_prefill_tokens_per_s": prefill_len * args.batch / prefill_cpu_s,
        "prefill_tokens_per_s": prefill_len * args.batch / prefill_s,
        "prefill_frames_per_s": prefill_len * args.batch / tpf / prefill_s,
        "prefill_tokens": prefill_len,
        "peak_rss_mb": peak_rss_bytes() / 1e6,
        "peak_over_start_mb": (peak_rss_bytes() - base) / 1e6,
    }


def run(args) -> int:
    """Every case, each in a fresh worker process; prints a JSON line per case, then the
    summary."""
    import dancelm_native as dn
    from dancelm_tools.model import config_for
    from dancelm_tools.random_model import make_model

    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, f"{args.config}.safetensors")
        make_model(args.config, 0, path)
        native = dn.Model.load(path)
        cfg = config_for(args.config, native.vocab_size)
        params = native.parameters
        # Weights read per decoding step: all but the position table (one row of it).
        step_bytes = 4 * (params - cfg.block_size * cfg.n_embd + cfg.n_embd)
        bf16_step_bytes = dn.Model.load(path, weights="bf16").step_weight_bytes
        bandwidth = copy_bandwidth()
        bound_steps = bandwidth / step_bytes
        bounds = {
            "native": bound_steps,
            "pytorch": bound_steps,
            "native-bf16": bandwidth / bf16_step_bytes,
        }
        del native
        impls = ("native", "pytorch") + (("native-bf16",) if args.bf16 else ())
        results = {}
        for batch in (1, 4):
            kv_bytes = 2 * 4 * cfg.n_layer * batch * cfg.block_size * cfg.n_embd
            for impl in impls:
                try:
                    r = run_worker(
                        "bench_sampler.py",
                        [
                            "--worker",
                            impl,
                            "--model",
                            path,
                            "--batch",
                            str(batch),
                            "--threads",
                            str(args.threads),
                            "--frames",
                            str(args.frames),
                            "--prefill-tokens",
                            str(args.prefill_tokens),
                            "--repeats",
                            str(args.repeats),
                        ],
                    )
                except RuntimeError as e:
                    print(e, file=sys.stderr)
                    return 1
                results[(impl, batch)] = r
                for phase in ("sample", "prefill"):
                    line = {
                        "config": args.config,
                        "parameters": params,
                        "impl": impl,
                        "batch": batch,
                        "phase": phase,
                        "threads": args.threads,
                        "tokens_per_s": round(r[f"{phase}_tokens_per_s"], 1),
                        "cpu_tokens_per_s": round(r[f"cpu_{phase}_tokens_per_s"], 1),
                        "frames_per_s": round(r[f"{phase}_frames_per_s"], 2),
                        "peak_rss_mb": round(r["peak_rss_mb"], 1),
                        "peak_over_start_mb": round(r["peak_over_start_mb"], 1),
                        "weights_mb": round(4 * params / 1e6, 1),
                        "kv_cache_mb": round(kv_bytes / 1e6, 1),
                    }
                    if phase == "sample":
                        line["decode_steps_per_s"] = round(r["sample_steps_per_s"], 1)
                        line["bandwidth_bound_steps_per_s"] = round(bounds[impl], 1)
                        line["fraction_of_bandwidth_bound"] = round(
                            r["sample_steps_per_s"] / bounds[impl], 3
                        )
                        line["cpu_fraction_of_bandwidth_bound"] = round(
                            r["cpu_sample_steps_per_s"] / bounds[impl], 3
                        )
                    else:
                        line["prefill_tokens"] = r["prefill_tokens"]
                    print(json.dumps(line), flush=True)
        n1, t1 = results[("native", 1)], results[("pytorch", 1)]
        memory_limit = 4 * params + 2 * 4 * cfg.n_layer * cfg.block_size * cfg.n_embd + 64e6
        summary = {
            "config": args.config,
            "summary": True,
            "threads": args.threads,
            "copy_bandwidth_gb_s": round(bandwidth / 1e9, 2),
            "native_vs_pytorch_sampling_batch1": round(
                n1["sample_tokens_per_s"] / t1["sample_tokens_per_s"], 2
            ),
            "native_vs_pytorch_sampling_batch4": round(
                results[("native", 4)]["sample_tokens_per_s"]
                / results[("pytorch", 4)]["sample_tokens_per_s"],
                2,
            ),
            "native_vs_pytorch_prefill_batch1": round(
                n1["prefill_tokens_per_s"] / t1["prefill_tokens_per_s"], 2
            ),
            "native_vs_pytorch_prefill_batch4": round(
                results[("native", 4)]["prefill_tokens_per_s"]
                / results[("pytorch", 4)]["prefill_tokens_per_s"],
                2,
            ),
            "native_fraction_of_bandwidth_bound_batch1": round(
                n1["sample_steps_per_s"] / bound_steps, 3
            ),
            "native_vs_pytorch_sampling_batch1_cpu": round(
                n1["cpu_sample_tokens_per_s"] / t1["cpu_sample_tokens_per_s"], 2
            ),
            "native_fraction_of_bandwidth_bound_batch1_cpu": round(
                n1["cpu_sample_steps_per_s"] / bound_steps, 3
            ),
            "native_peak_over_start_mb_batch1": round(n1["peak_over_start_mb"], 1),
            "memory_target_mb_batch1": round(memory_limit / 1e6, 1),
            "targets_met": {
                "speed_3x": n1["sample_tokens_per_s"] >= 3 * t1["sample_tokens_per_s"],
                "bandwidth_half": n1["sample_steps_per_s"] >= 0.5 * bound_steps,
                "memory": n1["peak_over_start_mb"] * 1e6 <= memory_limit,
            },
        }
        if args.bf16:
            b1 = results[("native-bf16", 1)]
            summary["native_bf16_vs_pytorch_sampling_batch1"] = round(
                b1["sample_tokens_per_s"] / t1["sample_tokens_per_s"], 2
            )
            summary["native_bf16_fraction_of_its_bandwidth_bound_batch1"] = round(
                b1["sample_steps_per_s"] / bounds["native-bf16"], 3
            )
        print(json.dumps(summary), flush=True)
    return 0
