"""The one add-on loader of the Blender scripts in scripts/blender/ (generate.py,
demo_scene.py, bench_blender.py, sidebar_screenshots.py, render_retarget_example.py): the
DanceLM add-on inside a running Blender, as installed in Blender, else this checkout's addon/
with the native module of $DANCELM_BUILD_DIR (default build/). Importing it also puts
scripts/ on sys.path, so a Blender script can import the dancelm_tools package.

A Blender script starts with (Blender's --python does not put the script's folder on
sys.path):
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import blender_addon  # noqa: E402
"""

from __future__ import annotations

import importlib
import os
import sys

import bpy

SCRIPTS = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if SCRIPTS not in sys.path:
    sys.path.insert(0, SCRIPTS)

from dancelm_tools import REPO, build_dir  # noqa: E402  (needs scripts/ on sys.path)
from dancelm_tools.cli import drop_mp_main  # noqa: E402


def ensure_addon(with_preferences: bool = False):
    """The add-on's package, enabled. with_preferences: enable the checkout's copy through
    addon_utils, so that its preferences exist (the sidebar reads them); otherwise it is only
    registered, which leaves the user's preferences alone."""
    import addon_utils

    if not hasattr(bpy.types, "DANCELM_OT_generate_continuation"):
        for mod in addon_utils.modules():
            if mod.__name__.split(".")[-1] == "dancelm":
                addon_utils.enable(mod.__name__, default_set=False)
                break
    if not hasattr(bpy.types, "DANCELM_OT_generate_continuation"):
        sys.path.insert(0, os.path.join(REPO, "addon"))
        os.environ.setdefault("DANCELM_BUILD_DIR", build_dir())
        if with_preferences:
            addon_utils.enable("dancelm", default_set=True)
        else:
            importlib.import_module("dancelm").register()
    cls = bpy.types.DANCELM_OT_generate_continuation
    return sys.modules[cls.__module__.rsplit(".", 1)[0]]


def script_argv() -> list:
    """A Blender script's own arguments: those after '--' when Blender runs it (`blender ...
    --python SCRIPT -- ARGS`), else the command line's when Python with the bpy module runs
    it (`python SCRIPT ARGS`)."""
    if "--" in sys.argv:
        return sys.argv[sys.argv.index("--") + 1 :]
    return sys.argv[1:] if sys.argv and sys.argv[0].endswith(".py") else []


def run_script(main) -> None:
    """A Blender script's entry point: main(script_argv()), exiting with its code unless 0."""
    code = main(script_argv())
    drop_mp_main()
    if code:
        sys.exit(code)
