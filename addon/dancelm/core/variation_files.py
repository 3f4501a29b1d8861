"""The files of a run's variations: OUT.bvh, OUT.v2.bvh, OUT.v3.bvh, ... (no bpy here).

One naming for the add-on (bvh_out), scripts/blender/generate.py and shot lists (bvh), and
`dancelm generate --variations V` (whose --underscore-names writes its older OUT_1.bvh ...
OUT_V.bvh instead). Saved scenes and shot lists name these files, so the naming stays.
Standard library only, and no relative imports: scripts/dancelm_tools/addon_core.py loads this
file by its path (a farm worker may have no native module to import the add-on with).
"""

from __future__ import annotations

import os


def variation_path(path: str, variation: int) -> str:
    """The file of variation `variation` (0-based) of a run writing `path`: the path itself,
    then <stem>.v2<ext>, <stem>.v3<ext>, ... (<ext> .bvh when `path` has none)."""
    if variation == 0:
        return path
    stem, ext = os.path.splitext(path)
    return f"{stem}.v{variation + 1}{ext or '.bvh'}"


def variation_paths(path: str, count: int) -> list:
    """The files of all `count` variations of a run writing `path`."""
    return [variation_path(path, k) for k in range(count)]
