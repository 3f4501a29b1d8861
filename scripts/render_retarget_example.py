"""Moved to scripts/blender/render_retarget_example.py; this old path runs it."""

import os
import runpy

runpy.run_path(
    os.path.join(os.path.dirname(__file__), "blender", "render_retarget_example.py"),
    run_name="__main__",
)
