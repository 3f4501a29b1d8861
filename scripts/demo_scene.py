"""Moved to scripts/blender/demo_scene.py; this old path runs it, for commands that name it."""

import os
import runpy

runpy.run_path(
    os.path.join(os.path.dirname(__file__), "blender", "demo_scene.py"), run_name="__main__"
)
