"""The Blender loader: the one place that puts this checkout's folders on sys.path, for
Blender's own Python (Debian's Blender 3.4 runs the system Python, the bpy module its own
venv: neither has this checkout's packages installed, and Blender's --python runs a file
without its folder on sys.path). Importing it puts scripts/blender/ first (the Blender
helpers: panel_layout, retarget_rigs, ...) and scripts/ (the dancelm_tools package), and
ensure_addon() gives the DanceLM add-on: the one installed in Blender, else this checkout's
addon/ with the native module of $DANCELM_BUILD_DIR (default build/).

Two ways through it:
- A script of scripts/blender/ (generate.py, demo_scene.py, bench_blender.py,
  sidebar_screenshots.py, render_retarget_example.py) runs this file first, then imports it:
      runpy.run_path(os.path.join(os.path.dirname(os.path.abspath(__file__)), "blender_addon.py"))
      import blender_addon
- Any other script runs through it (the Blender test scenarios do, tests/blender/conftest.py):
      blender --background --python scripts/blender/blender_addon.py -- SCRIPT ARGS...
      python scripts/blender/blender_addon.py SCRIPT ARGS...   (Python with the bpy module)
  SCRIPT's own folder goes on sys.path too, and SCRIPT runs as __main__ with ARGS as its
  arguments (after '--' under Blender, as script_argv() reads them).
"""

from __future__ import annotations

import importlib
import os
import runpy
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
SCRIPTS = os.path.dirname(HERE)


def put_first_on_path(folder: str) -> None:
    """The one sys.path edit of the project (the module's docstring says why): `folder`
    first, ahead of scripts/ (whose scripts/generate.py is no module of scripts/blender's)."""
    if sys.path[:1] != [folder]:
        if folder in sys.path:
            sys.path.remove(folder)
        sys.path.insert(0, folder)


put_first_on_path(SCRIPTS)
put_first_on_path(HERE)

import bpy  # noqa: E402

from dancelm_tools import REPO, build_dir  # noqa: E402  (scripts/ is on sys.path now)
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
        addon = checkout_addon()
        if with_preferences:
            addon_utils.enable("dancelm", default_set=True)
        else:
            addon.register()
    cls = bpy.types.DANCELM_OT_generate_continuation
    return sys.modules[cls.__module__.rsplit(".", 1)[0]]


def checkout_addon():
    """This checkout's add-on package (addon/dancelm), imported but not registered, with the
    native module of $DANCELM_BUILD_DIR (default build/)."""
    put_first_on_path(os.path.join(REPO, "addon"))
    os.environ.setdefault("DANCELM_BUILD_DIR", build_dir())
    return importlib.import_module("dancelm")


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


def _run_given_script() -> None:
    """`--python blender_addon.py -- SCRIPT ARGS` / `python blender_addon.py SCRIPT ARGS`:
    SCRIPT as __main__, its folder first on sys.path, ARGS where script_argv() finds them."""
    args = script_argv()
    if not args:
        sys.exit("blender_addon.py: error: name the script to run (SCRIPT ARGS...)")
    script = os.path.abspath(args[0])
    put_first_on_path(os.path.dirname(script))
    if "--" in sys.argv:
        sys.argv = sys.argv[: sys.argv.index("--") + 1] + args[1:]
    else:
        sys.argv = [script, *args[1:]]
    runpy.run_path(script, run_name="__main__")


if __name__ == "__main__":
    _run_given_script()
