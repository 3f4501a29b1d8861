"""Moved to scripts/blender/bench_blender.py; this old path runs it, for commands that name it."""

import os
import runpy

runpy.run_path(
    os.path.join(os.path.dirname(__file__), "blender", "bench_blender.py"), run_name="__main__"
)
