"""The DanceLM add-on inside a running Blender, for the Blender scripts of scripts/
(generate.py, demo_scene.py, bench_blender.py, sidebar_screenshots.py): the package as
installed in Blender, else this checkout's addon/ with the native module of
$DANCELM_BUILD_DIR (default build/)."""
from __future__ import annotations

import importlib
import os
import sys

import bpy

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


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
        os.environ.setdefault("DANCELM_BUILD_DIR", os.path.join(REPO, "build"))
        if with_preferences:
            addon_utils.enable("dancelm", default_set=True)
        else:
            importlib.import_module("dancelm").register()
    cls = bpy.types.DANCELM_OT_generate_continuation
    return sys.modules[cls.__module__.rsplit(".", 1)[0]]
