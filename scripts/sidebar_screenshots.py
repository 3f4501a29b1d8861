"""Moved to scripts/blender/sidebar_screenshots.py; this old path runs it."""

import os
import runpy

runpy.run_path(
    os.path.join(os.path.dirname(__file__), "blender", "sidebar_screenshots.py"),
    run_name="__main__",
)
