"""Times dancelm.generate_continuation in headless Blender: the demo scene's rig and arm
keys (scripts/blender/demo_scene.py), N frames generated with the arms controlled, several runs;
prints the median of the sampler's time and of the whole operator (keys read, sampled,
written), and the CPU time the operator took (all threads: on a busy machine the wall
time is longer than the work).

    blender --background --factory-startup --python scripts/blender/bench_blender.py -- \\
        [--frames 300] [--runs 5] [--model FILE] [--threads 0] [--controlled ...]

With --load (default 64 variations x 3,000 frames: --variations, --frames) it measures the
operator under load instead, phase by phase as the modal operator runs them: how soon a
cancel ends the sampler (--cancel-after seconds into a run), the longest gap between the
sampler's progress reports (the UI shows one per timer tick), the longest of the writing
steps the operator spreads over its timer's ticks and their total, and the memory the
written keys take (resident memory before and after writing, over the keys written: bytes
per key, times keys).
"""

from __future__ import annotations

import argparse
import json
import os
import runpy
import statistics
import time

import bpy

# Blender's --python puts no folder on sys.path: the loader beside this file does.
runpy.run_path(os.path.join(os.path.dirname(os.path.abspath(__file__)), "blender_addon.py"))
import blender_addon
import demo_scene


def main(argv) -> int:
    p = argparse.ArgumentParser(prog="bench_blender.py")
    p.add_argument("--frames", type=int, default=300)
    p.add_argument("--runs", type=int, default=5)
    p.add_argument("--model", default="")
    p.add_argument("--threads", type=int, default=0)
    p.add_argument("--controlled", default="left_shoulder,left_elbow,right_shoulder,right_elbow")
    p.add_argument("--load", action="store_true", help="the operator under load (see above)")
    p.add_argument("--variations", type=int, default=64, help="--load: variations")
    p.add_argument("--cancel-after", type=float, default=3.0, help="--load: seconds")
    args = p.parse_args(argv)
    if args.load:
        return bench_load(args)

    scene_file = os.path.join(bpy.app.tempdir or "/tmp", "dancelm_bench_scene.blend")
    demo_scene.main(
        ["--out", scene_file, "--prompt-end", "60", "--gesture-end", str(60 + args.frames)]
    )
    bpy.ops.wm.open_mainfile(filepath=scene_file)
    addon = demo_scene.addon_package()
    sampler, operator, cpu = [], [], []
    for run in range(args.runs):
        t0, c0 = time.perf_counter(), time.process_time()
        ret = bpy.ops.dancelm.generate_continuation(
            armature="SMPL",
            frames=args.frames,
            controlled=args.controlled,
            seed=run,
            model_path=args.model,
            threads=args.threads,
        )
        operator.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        assert ret == {"FINISHED"}, ret
        sampler.append(float(bpy.data.objects["SMPL"].animation_data.action["dancelm"]["seconds"]))
    model = addon.models.load(addon.models.resolve_path(args.model))
    print(
        f"bench_blender.py: Blender {bpy.app.version_string}, model {os.path.basename(model.path)} "
        f"({model.parameters / 1e6:.2f}M parameters), {args.frames} frames, {args.runs} runs, "
        f"threads {args.threads or 'all'}"
    )
    print(
        f"bench_blender.py: sampler median {statistics.median(sampler):.2f} s "
        f"(min {min(sampler):.2f}, max {max(sampler):.2f}); whole operator median "
        f"{statistics.median(operator):.2f} s, its CPU time median {statistics.median(cpu):.2f} s"
    )
    if hasattr(os, "getloadavg"):
        print(
            f"bench_blender.py: load average at the end {os.getloadavg()[0]:.1f} "
            f"on {os.cpu_count()} CPUs"
        )
    return 0


def rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def bench_load(args) -> int:
    import threading

    frames = args.frames if args.frames != 300 else 3000
    scene_file = os.path.join(bpy.app.tempdir or "/tmp", "dancelm_bench_load_scene.blend")
    demo_scene.main(["--out", scene_file, "--prompt-end", "60", "--gesture-end", str(60 + frames)])
    bpy.ops.wm.open_mainfile(filepath=scene_file)
    addon = demo_scene.addon_package()
    settings = addon.job.Settings(
        armature="SMPL",
        frames=frames,
        variations=args.variations,
        controlled=[j for j in args.controlled.split(",") if j],
        seed=1,
        model_path=args.model,
        threads=args.threads,
    )
    scene = bpy.context.scene
    out = {"frames": frames, "variations": args.variations, "threads": args.threads or "all"}

    # A cancel some seconds into a run.
    job = addon.job.GenerationJob(scene, settings)
    token = addon.native_loader.native().CancelToken()
    ended = {}

    def work():
        try:
            job.run(cancel=token)
        except Exception as e:  # Cancelled
            ended["error"] = type(e).__name__
        ended["at"] = time.perf_counter()

    thread = threading.Thread(target=work)
    thread.start()
    time.sleep(args.cancel_after)
    t_cancel = time.perf_counter()
    token.cancel()
    thread.join()
    out["cancel_latency_s"] = round(ended["at"] - t_cancel, 3)
    out["cancel_ended_with"] = ended.get("error", "finished")

    # The whole run, its progress reports timed.
    job = addon.job.GenerationJob(scene, settings)
    reports = []
    t0, c0 = time.perf_counter(), time.process_time()
    job.run(progress=lambda done, total: reports.append(time.perf_counter()) or True)
    sample_s = time.perf_counter() - t0
    gaps = [b - a for a, b in zip([t0] + reports, reports)]
    out.update(
        sample_s=round(sample_s, 2),
        sample_cpu_s=round(time.process_time() - c0, 2),
        frames_per_s=round(job.timeline.model_frames * args.variations / sample_s, 1),
        progress_reports=len(reports),
        longest_progress_gap_s=round(max(gaps), 3),
    )

    # Writing, in the operator's steps.
    source = bpy.data.objects["SMPL"].animation_data.action
    keys_before = sum(len(fc.keyframe_points) for fc in addon.action_compat.action_fcurves(
        source, bpy.data.objects["SMPL"]))  # fmt: skip
    rss_before = rss_bytes()
    steps = []
    t_write = time.perf_counter()
    last = t_write
    for _ in job.apply_steps():
        now = time.perf_counter()
        steps.append(now - last)
        last = now
    steps.append(time.perf_counter() - last)
    write_s = time.perf_counter() - t_write
    keys = sum(
        len(fc.keyframe_points) - 0
        for a in job.actions
        for fc in addon.action_compat.action_fcurves(a, bpy.data.objects["SMPL"])
    ) - keys_before * len(job.actions)
    grown = rss_bytes() - rss_before
    out.update(
        write_s=round(write_s, 2),
        write_steps=len(steps),
        longest_write_step_s=round(max(steps), 3),
        keys_written=keys,
        memory_grown_bytes=grown,
        bytes_per_key=round(grown / max(1, keys), 1),
    )
    if hasattr(os, "getloadavg"):
        out["load_average_1min"] = round(os.getloadavg()[0], 2)
    print("bench_blender.py --load: " + json.dumps(out))
    return 0


if __name__ == "__main__":
    blender_addon.run_script(main)
