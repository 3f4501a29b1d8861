"""Finds and imports the native module dancelm_native.

Where it may be, in the order tried:
1. ``native/`` inside the add-on folder (the legacy zip carries the built ``.so`` there);
2. an installed package (a Blender 4.2+ extension installs the wheel from ``wheels/``);
3. the build folder named by the environment variable ``DANCELM_BUILD_DIR`` (a checkout:
   Blender ignores PYTHONPATH unless started with --python-use-system-env).
Installed as an extension (package ``bl_ext.*``), the wheel Blender installed comes first.
"""

from __future__ import annotations

import glob
import importlib
import importlib.util
import os
import sys

# The add-on folder (this file is in its core/): the legacy zip puts the .so in its native/.
_HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
_module = None


class NativeModuleMissing(ImportError):
    pass


def _load_from_file(path: str):
    spec = importlib.util.spec_from_file_location("dancelm_native", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    sys.modules["dancelm_native"] = module
    return module


def native():
    """The dancelm_native module (imported once)."""
    global _module
    if _module is not None:
        return _module
    if "dancelm_native" in sys.modules:
        _module = sys.modules["dancelm_native"]
        return _module
    as_extension = __name__.startswith("bl_ext.")
    if as_extension:
        try:
            _module = importlib.import_module("dancelm_native")
            return _module
        except ImportError:
            pass
    bundled = sorted(
        glob.glob(os.path.join(_HERE, "native", "dancelm_native*.so"))
        + glob.glob(os.path.join(_HERE, "native", "dancelm_native*.pyd"))
    )
    if bundled:
        _module = _load_from_file(bundled[0])
        return _module
    try:
        _module = importlib.import_module("dancelm_native")
        return _module
    except ImportError:
        pass
    build = os.environ.get("DANCELM_BUILD_DIR", "")
    found = sorted(glob.glob(os.path.join(build, "dancelm_native*.so"))) if build else []
    if found:
        _module = _load_from_file(found[0])
        return _module
    raise NativeModuleMissing(
        "dancelm: the native module dancelm_native was not found (looked in "
        f"{os.path.join(_HERE, 'native')}, the installed packages and DANCELM_BUILD_DIR="
        f"'{build}'); install the add-on zip made by scripts/package_addon.py"
    )
