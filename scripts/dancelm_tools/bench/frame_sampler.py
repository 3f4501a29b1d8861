"""The native frame-level model against the flat GPT of about the same size, in the same run
and on the same threads: the logic behind scripts/bench_frame_sampler.py, whose help says
what it measures. worker() measures one case (in its own process); run() drives them.
"""

from __future__ import annotations

import json
import os
import tempfile

from dancelm_tools.bench.process import peak_rss_bytes, rss_bytes, run_worker, timed

FLAT_OF = {"frame-tiny": "tiny", "frame-demo": "demo", "frame-paper": "paper"}
TARGETS = {
    "frame-demo": {"sample_frames_per_s_batch1": 150, "prefill_frames_per_s": 2000},
    "frame-paper": {"sample_frames_per_s_batch1": 30},
}


def worker(args) -> dict:
    import numpy as np

    import dancelm_native as dn

    base = rss_bytes()
    model = dn.Model.load(args.model)
    tok = model.tokenizer
    frames = args.frames
    rng = np.random.default_rng(0)

    def sample():
        model.generate(frames, variations=args.batch, seed=0, threads=args.threads)

    frames_bak = frames
    frames = 2
    sample()  # warm-up
    frames = frames_bak
    out = {"architecture": model.architecture, "parameters": model.parameters}
    s, c = timed(sample, args.repeats)
    out.update(
        sample_frames_per_s=frames * args.batch / s, cpu_sample_frames_per_s=frames * args.batch / c
    )
    if model.architecture == "frame":
        n = min(model.window_frames, 256)
        bins = rng.integers(0, tok.bins, (args.batch, n, tok.channels)).astype(np.int32)
        prefix = np.asarray([tok.prefix({})] * args.batch, dtype=np.int32)

        def prefill():
            d = model.frame_decoder(args.batch)
            d.set_threads(args.threads)
            d.feed_prefix(prefix)
            d.feed_frames(bins)

        s, c = timed(prefill, args.repeats)
        out.update(
            prefill_frames=n,
            prefill_frames_per_s=n * args.batch / s,
            cpu_prefill_frames_per_s=n * args.batch / c,
        )
        # The frames a slide refills: those the native window keeps (one position a frame).
        keep = dn.ContextWindow(model.block_size, tok.prefix_length, 1).keep_frames
        out["slide_refill_frames"] = keep
        out["slide_cost_ms"] = 1e3 * keep / out["prefill_frames_per_s"] if args.batch == 1 else None
    else:
        n = min(model.block_size, 1024)
        ids = rng.integers(0, tok.bins, (args.batch, n)).astype(np.int32)

        def prefill():
            d = model.decoder(args.batch)
            d.set_threads(args.threads)
            d.feed(ids)

        s, c = timed(prefill, args.repeats)
        out.update(
            prefill_frames=n / tok.tokens_per_frame,
            prefill_frames_per_s=n * args.batch / tok.tokens_per_frame / s,
            cpu_prefill_frames_per_s=n * args.batch / tok.tokens_per_frame / c,
        )
    if args.batch == 1:  # scoring a clip longer than the window (its slides included)
        clip = model.generate(
            min(3 * model.window_frames, 600) if model.architecture == "frame" else 30,
            seed=1,
            threads=args.threads,
        )[0]
        s, _ = timed(lambda: model.score(clip, threads=args.threads), 1)
        out.update(score_frames=clip.frames, score_frames_per_s=clip.frames / s)
    out["peak_rss_mb"] = peak_rss_bytes() / 1e6
    out["peak_over_start_mb"] = (peak_rss_bytes() - base) / 1e6
    return out


def run_case(path: str, batch: int, frames: int, args) -> dict:
    return run_worker(
        "bench_frame_sampler.py",
        [
            "--worker",
            "--model",
            path,
            "--batch",
            str(batch),
            "--threads",
            str(args.threads),
            "--frames",
            str(frames),
            "--repeats",
            str(args.repeats),
        ],
    )


def run(args) -> int:
    """The frame model's and the flat model's cases, each in a fresh worker process; prints
    a JSON line per case, then the summary with the targets."""
    from dancelm_tools.random_model import make_model

    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        frame_path = args.model or os.path.join(tmp, "frame.safetensors")
        if not args.model:
            make_model(args.config, 0, frame_path)
        flat_path = os.path.join(tmp, "flat.safetensors")
        make_model(FLAT_OF[args.config], 0, flat_path)
        for name, path, frames in (
            ("frame", frame_path, args.frames),
            ("flat", flat_path, args.flat_frames),
        ):
            for batch in (1, 4):
                r = run_case(path, batch, frames, args)
                results[(name, batch)] = r
                line = {
                    "config": args.config if name == "frame" else FLAT_OF[args.config],
                    "architecture": r["architecture"],
                    "parameters": r["parameters"],
                    "batch": batch,
                    "threads": args.threads,
                    **{
                        k: (round(v, 2) if isinstance(v, float) else v)
                        for k, v in r.items()
                        if k not in ("architecture", "parameters")
                    },
                }
                print(json.dumps(line), flush=True)
    f1, g1 = results[("frame", 1)], results[("flat", 1)]
    summary = {
        "summary": True,
        "config": args.config,
        "threads": args.threads,
        "frame_parameters": f1["parameters"],
        "flat_parameters": g1["parameters"],
        "frame_sample_frames_per_s_batch1": round(f1["sample_frames_per_s"], 1),
        "frame_sample_frames_per_s_batch4": round(results[("frame", 4)]["sample_frames_per_s"], 1),
        "flat_sample_frames_per_s_batch1": round(g1["sample_frames_per_s"], 2),
        "flat_sample_frames_per_s_batch4": round(results[("flat", 4)]["sample_frames_per_s"], 2),
        "speedup_vs_flat_batch1": round(f1["sample_frames_per_s"] / g1["sample_frames_per_s"], 1),
        "speedup_vs_flat_batch4": round(
            results[("frame", 4)]["sample_frames_per_s"]
            / results[("flat", 4)]["sample_frames_per_s"],
            1,
        ),
        "frame_prefill_frames_per_s_batch1": round(f1["prefill_frames_per_s"], 1),
        "frame_slide_cost_ms": round(f1["slide_cost_ms"], 1),
        "frame_score_frames_per_s": round(f1["score_frames_per_s"], 1),
        "flat_score_frames_per_s": round(g1["score_frames_per_s"], 1),
    }
    targets = dict(TARGETS.get(args.config, {}))
    met = {"speedup_10x": summary["speedup_vs_flat_batch1"] >= 10}
    if "sample_frames_per_s_batch1" in targets:
        met["sample_frames_per_s_batch1"] = (
            summary["frame_sample_frames_per_s_batch1"] >= targets["sample_frames_per_s_batch1"]
        )
    if "prefill_frames_per_s" in targets:
        met["prefill_frames_per_s"] = (
            summary["frame_prefill_frames_per_s_batch1"] >= targets["prefill_frames_per_s"]
        )
    summary["targets"] = targets
    summary["targets_met"] = met
    print(json.dumps(summary), flush=True)
    return 0
