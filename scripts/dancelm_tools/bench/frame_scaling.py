"""How the frame-level sampler's throughput grows with the batch of variations and the
threads, beside the FLOP ceiling of the same run: the logic behind
`scripts/bench_frame_sampler.py --scaling`. Each case (variations x threads) runs in a fresh
process; it measures, in that process, the native matrix product's GFLOP/s at the model's
widest layer on the same threads, and reports the generated frames/s (wall clock and per
CPU-second, medians of --repeats runs), the model's FLOPs per generated frame, the ceiling
they imply (GFLOP/s / FLOPs per frame) and the load average around the case.
"""

from __future__ import annotations

import json
import os
import statistics

from dancelm_tools.bench.process import run_worker, timed

TARGETS = {"frames_per_s_64_variations_1_thread": 900, "speedup_2_threads_64_variations": 1.7}


def frame_flops(config: dict, frames: int, prompt_frames: int = 0, prefix: int = 0) -> dict:
    """Multiply-add FLOPs (2 per multiply-add) of generating `frames` frames with the frame
    model `config` (its model_config), per generated frame: the temporal step of each frame,
    the channel decoder over its channels, the heads, and the window's refills when it
    slides (where the native window slides, and refilling the frames it keeps)."""
    import dancelm_native as dn

    D, d, C, B = config["n_embd"], config["dec_embd"], config["channels"], config["bins"]
    K, E = config["mixtures"], config["bin_embd"]
    window = dn.ContextWindow(prefix + config["block_frames"], prefix, 1)  # a position a frame

    def temporal(context: int) -> float:  # one frame's position through the temporal stack
        per_layer = 24 * D * D + 4 * context * D
        return config["n_layer"] * per_layer + 2 * C * E * D + 2 * C * D

    decoder = 2 * D * d  # ctx_in, once per frame
    for p in range(C):
        decoder += config["dec_layer"] * (24 * d * d + 4 * (p + 1) * d)
        decoder += 2 * d * 3 * K + (2 * d * B if config.get("softmax") else 0)
    total_temporal = refill = 0.0
    for first, k0, kend in window.windows(prompt_frames + frames):
        if first > 0 and k0 >= prompt_frames:  # slid while generating: refill the kept frames
            refill += sum(temporal(prefix + i + 1) for i in range(k0 - first))
        for k in range(max(k0, prompt_frames), kend + 1):
            total_temporal += temporal(prefix + (k - first) + 1)
    per_frame = (total_temporal + refill) / frames + decoder
    return {
        "flops_per_frame": per_frame,
        "temporal_per_frame": total_temporal / frames,
        "refill_per_frame": refill / frames,
        "decoder_per_frame": decoder,
    }


def worker(args) -> dict:
    import dancelm_native as dn

    model = dn.Model.load(args.model)
    info = model.info()
    config = info["config"]
    load_before = os.getloadavg()[0]
    # The ceiling: the matrix product at the model's widest layer (n_embd -> 4 n_embd), with
    # as many rows as the blocks' largest calls, on the same threads.
    shape = (192, config["n_embd"], 4 * config["n_embd"])
    gflops = dn.kernel_linear_gflops(*shape, args.threads)
    model.generate(2, variations=args.batch, seed=0, threads=args.threads)  # warm-up

    def sample():
        model.generate(args.frames, variations=args.batch, seed=0, threads=args.threads)

    s, c = timed(sample, args.repeats)
    gflops_after = dn.kernel_linear_gflops(*shape, args.threads)
    flops = frame_flops(config, args.frames, prefix=model.tokenizer.prefix_length)
    peak = statistics.median([gflops, gflops_after])
    fps = args.frames * args.batch / s
    return {
        "variations": args.batch,
        "threads": args.threads,
        "frames": args.frames,
        "frames_per_s": fps,
        "cpu_frames_per_s": args.frames * args.batch / c,
        "seconds_per_run": s,
        "kernel_gflops": peak,
        "mflop_per_frame": flops["flops_per_frame"] / 1e6,
        "ceiling_frames_per_s": peak * 1e9 / flops["flops_per_frame"],
        "fraction_of_ceiling": fps * flops["flops_per_frame"] / (peak * 1e9),
        "achieved_gflops": fps * flops["flops_per_frame"] / 1e9,
        "load_average_before": load_before,
        "load_average_after": os.getloadavg()[0],
    }


def run(args) -> int:
    """Every (variations, threads) case in its own worker; a JSON line each, then the summary
    with the targets."""
    from dancelm_tools import REPO

    model = args.model or os.path.join(REPO, "addon", "dancelm", "models", "demo.safetensors")
    variations = [int(v) for v in args.variations.split(",")]
    threads = [int(t) for t in args.thread_counts.split(",")]
    results = {}
    for t in threads:
        for v in variations:
            r = run_worker(
                "bench_frame_sampler.py",
                [
                    "--worker-scaling",
                    "--model",
                    model,
                    "--batch",
                    str(v),
                    "--threads",
                    str(t),
                    "--frames",
                    str(args.frames),
                    "--repeats",
                    str(args.repeats),
                ],
            )
            results[(v, t)] = r
            print(json.dumps({k: round(x, 3) if isinstance(x, float) else x for k, x in r.items()}))
    summary = {"summary": True, "model": os.path.relpath(model, REPO), "frames": args.frames}
    for (v, t), r in sorted(results.items()):
        summary[f"frames_per_s_{v}v_{t}t"] = round(r["frames_per_s"], 1)
    met = {}
    if (64, 1) in results:
        summary["ceiling_frames_per_s_64v_1t"] = round(results[(64, 1)]["ceiling_frames_per_s"], 1)
        met["frames_per_s_64_variations_1_thread"] = (
            results[(64, 1)]["frames_per_s"] >= TARGETS["frames_per_s_64_variations_1_thread"]
        )
    if (64, 1) in results and (64, 2) in results:
        speedup = results[(64, 2)]["frames_per_s"] / results[(64, 1)]["frames_per_s"]
        summary["speedup_2_threads_64_variations"] = round(speedup, 2)
        met["speedup_2_threads_64_variations"] = (
            speedup >= TARGETS["speedup_2_threads_64_variations"]
        )
    if (1, 1) in results:
        summary["batch1_ms_per_frame_1t"] = round(1e3 / results[(1, 1)]["frames_per_s"], 3)
    summary["targets"] = TARGETS
    summary["targets_met"] = met
    summary["load_average_1min"] = round(os.getloadavg()[0], 2)
    print(json.dumps(summary), flush=True)
    return 0
