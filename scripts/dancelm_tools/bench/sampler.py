"""Speed of the native sampler against the PyTorch reference decoding (KV cache), on the
same weights and the same thread count, at batch 1 and 4: tokens/s and frames/s for
sampling and for prefill, peak memory, and the native decoding rate as a fraction of the
memory-bandwidth bound measured in the same run (weight bytes read per decoding step
divided by a large-copy bandwidth). Prints one JSON line per case, then a summary line.

    bench_sampler.py [--config demo|paper] [--json] [--threads N] [--frames F]
                     [--repeats R] [--bf16]

Each case runs in a fresh process so that its peak memory is its own, and times R runs of
sampling and of prefill, reporting the median. Besides wall-clock rates it reports the
rates per CPU-second of the process (cpu_* fields): on a machine shared with other work
the wall clock also counts the time other programs held the cores. --bf16 adds the
native sampler with bf16 weights (an option; fp32 is the reference), whose bandwidth
bound counts its own (halved) weight bytes. This is a figure-printing script, not a
timed test.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))


def rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def peak_rss_bytes() -> int:
    """VmHWM: the peak of this process image (ru_maxrss would carry the parent's peak
    across fork and exec)."""
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) * 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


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


def worker(args) -> dict:
    """One implementation at one batch size: sampling then prefill. Runs in its own process."""
    import numpy as np
    threads = args.threads
    if args.impl == "pytorch":
        import torch
        torch.set_num_threads(threads)
        from model_file import read_model_file
        from model import sample_frames
        import dancelm_native as dn
        base = rss_bytes()
        model, meta = read_model_file(args.model)
        tok = dn.Tokenizer(meta["tokenizer"])
        cfg = model.config
        prefix = list(tok.prefix({}))

        def sample():
            sample_frames(model, prefix, args.frames, tok.channels, tok.bins, tok.sep_id,
                          batch=args.batch, generator=torch.Generator().manual_seed(0))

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

    def timed(fn, *a):
        """Median wall and CPU seconds of args.repeats runs."""
        walls, cpus = [], []
        for _ in range(args.repeats):
            t, c = time.perf_counter(), time.process_time()
            fn(*a)
            walls.append(time.perf_counter() - t)
            cpus.append(time.process_time() - c)
        return statistics.median(walls), statistics.median(cpus)

    sample_s, sample_cpu_s = timed(sample)
    prefill(ids[:, :64])
    prefill_s, prefill_cpu_s = timed(prefill, ids)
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


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", choices=["tiny", "demo", "paper", "frame-tiny", "frame-demo",
                                        "frame-paper"], default="demo",
                   help="flat sizes; frame-* runs bench_frame_sampler.py (frame model against "
                        "the flat one of the same size)")
    p.add_argument("--json", action="store_true", help="JSON lines only (no table)")
    p.add_argument("--threads", type=int, default=os.cpu_count())
    p.add_argument("--frames", type=int, default=12, help="frames sampled per case")
    p.add_argument("--prefill-tokens", type=int, default=1024)
    p.add_argument("--repeats", type=int, default=3, help="timed runs per case (median)")
    p.add_argument("--bf16", action="store_true", help="also native with bf16 weights")
    p.add_argument("--worker", dest="impl", choices=["native", "native-bf16", "pytorch"],
                   help=argparse.SUPPRESS)
    p.add_argument("--model", help=argparse.SUPPRESS)
    p.add_argument("--batch", type=int, default=1, help=argparse.SUPPRESS)
    args, rest = p.parse_known_args(argv)
    if args.config.startswith("frame-"):
        import bench_frame_sampler
        return bench_frame_sampler.main(["--config", args.config, "--threads", str(args.threads),
                                         "--repeats", str(args.repeats)] + rest)
    if rest:
        p.error(f"unrecognized arguments: {' '.join(rest)}")
    if args.impl:
        print(json.dumps(worker(args)))
        return 0

    sys.path.insert(0, HERE)
    from make_model import make_model
    from model import config_for
    import dancelm_native as dn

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
        bounds = {"native": bound_steps, "pytorch": bound_steps,
                  "native-bf16": bandwidth / bf16_step_bytes}
        del native
        impls = ("native", "pytorch") + (("native-bf16",) if args.bf16 else ())
        results = {}
        for batch in (1, 4):
            kv_bytes = 2 * 4 * cfg.n_layer * batch * cfg.block_size * cfg.n_embd
            for impl in impls:
                cmd = [sys.executable, os.path.abspath(__file__), "--worker", impl, "--model", path,
                       "--batch", str(batch), "--threads", str(args.threads),
                       "--frames", str(args.frames), "--prefill-tokens", str(args.prefill_tokens),
                       "--repeats", str(args.repeats)]
                env = dict(os.environ, PYTHONPATH=os.pathsep.join(
                    [HERE] + [x for x in sys.path if x and "dancelm" not in x.lower()] +
                    [os.path.dirname(dn.__file__)]))
                out = subprocess.run(cmd, capture_output=True, text=True, env=env)
                if out.returncode != 0:
                    print(out.stderr, file=sys.stderr)
                    return 1
                r = json.loads(out.stdout.strip().splitlines()[-1])
                results[(impl, batch)] = r
                for phase in ("sample", "prefill"):
                    line = {
                        "config": args.config, "parameters": params, "impl": impl,
                        "batch": batch, "phase": phase, "threads": args.threads,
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
                        line["fraction_of_bandwidth_bound"] = round(r["sample_steps_per_s"] / bounds[impl], 3)
                        line["cpu_fraction_of_bandwidth_bound"] = round(
                            r["cpu_sample_steps_per_s"] / bounds[impl], 3)
                    else:
                        line["prefill_tokens"] = r["prefill_tokens"]
                    print(json.dumps(line), flush=True)
        n1, t1 = results[("native", 1)], results[("pytorch", 1)]
        memory_limit = 4 * params + 2 * 4 * cfg.n_layer * cfg.block_size * cfg.n_embd + 64e6
        summary = {
            "config": args.config, "summary": True, "threads": args.threads,
            "copy_bandwidth_gb_s": round(bandwidth / 1e9, 2),
            "native_vs_pytorch_sampling_batch1": round(n1["sample_tokens_per_s"] / t1["sample_tokens_per_s"], 2),
            "native_vs_pytorch_sampling_batch4": round(results[("native", 4)]["sample_tokens_per_s"] /
                                                       results[("pytorch", 4)]["sample_tokens_per_s"], 2),
            "native_vs_pytorch_prefill_batch1": round(n1["prefill_tokens_per_s"] / t1["prefill_tokens_per_s"], 2),
            "native_vs_pytorch_prefill_batch4": round(results[("native", 4)]["prefill_tokens_per_s"] /
                                                      results[("pytorch", 4)]["prefill_tokens_per_s"], 2),
            "native_fraction_of_bandwidth_bound_batch1": round(n1["sample_steps_per_s"] / bound_steps, 3),
            "native_vs_pytorch_sampling_batch1_cpu": round(
                n1["cpu_sample_tokens_per_s"] / t1["cpu_sample_tokens_per_s"], 2),
            "native_fraction_of_bandwidth_bound_batch1_cpu": round(
                n1["cpu_sample_steps_per_s"] / bound_steps, 3),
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
                b1["sample_tokens_per_s"] / t1["sample_tokens_per_s"], 2)
            summary["native_bf16_fraction_of_its_bandwidth_bound_batch1"] = round(
                b1["sample_steps_per_s"] / bounds["native-bf16"], 3)
        print(json.dumps(summary), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
