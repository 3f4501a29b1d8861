"""The add-on's core modules that need only the standard library (addon/dancelm/core/:
params, variation_files, condition_words, output_paths), for the tools and the farm runtime,
so that both share the add-on's one copy of those rules (the add-on is packaged alone and
cannot import these tools). Each is loaded from its file, as module dancelm_addon_core_NAME:
importing it as dancelm.core.NAME would run the add-on package's __init__, which imports the
core modules that need numpy and the native module, and a farm worker's python3 has neither.
Those files therefore use no relative imports.
"""

from __future__ import annotations

import importlib.util
import os
import sys

from dancelm_tools import REPO


def load(name: str):
    """addon/dancelm/core/<name>.py, loaded once."""
    module_name = f"dancelm_addon_core_{name}"
    if module_name in sys.modules:
        return sys.modules[module_name]
    path = os.path.join(REPO, "addon", "dancelm", "core", f"{name}.py")
    spec = importlib.util.spec_from_file_location(module_name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[module_name] = module  # (dataclasses look their module up there)
    spec.loader.exec_module(module)
    return module
