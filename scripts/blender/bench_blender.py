"""Times dancelm.generate_continuation in headless Blender: the demo scene's rig and arm
keys (scripts/blender/demo_scene.py), N frames generated with the arms controlled, several runs;
prints the median of the sampler's time and of the whole operator (keys read, sampled,
written), and the CPU time the operator took (all threads: on a busy machine the wall
time is longer than the work).

    blender --background --factory-startup --python scripts/blender/bench_blender.py -- \\
        [--frames 300] [--runs 5] [--model FILE] [--threads 0] [--controlled ...]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

import bpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import blender_addon
import demo_scene


def main(argv) -> int:
    p = argparse.ArgumentParser(prog="bench_blender.py")
    p.add_argument("--frames", type=int, default=300)
    p.add_argument("--runs", type=int, default=5)
    p.add_argument("--model", default="")
    p.add_argument("--threads", type=int, default=0)
    p.add_argument("--controlled", default="left_shoulder,left_elbow,right_shoulder,right_elbow")
    args = p.parse_args(argv)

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


if __name__ == "__main__":
    blender_addon.run_script(main)
