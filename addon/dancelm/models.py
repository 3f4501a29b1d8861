"""Which model file the add-on uses, and loading it once.

The model is the operator's `model_path` if given, else the add-on preference, else the
bundled demo model (models/demo.safetensors inside the add-on).
"""

from __future__ import annotations

import os

from .core.native_loader import native

BUNDLED_MODEL = os.path.join(
    os.path.dirname(os.path.abspath(__file__)), "models", "demo.safetensors"
)

_cache: dict = {}


class ModelError(ValueError):
    pass


def resolve_path(explicit: str = "", preference: str = "") -> str:
    import bpy

    for candidate in (explicit, preference):
        if candidate:
            return os.path.abspath(bpy.path.abspath(candidate))
    return BUNDLED_MODEL


def load(path: str):
    """The loaded native Model for `path` (cached while the file is unchanged)."""
    try:
        st = os.stat(path)
    except OSError as e:
        raise ModelError(f"model file '{path}' cannot be read: {e.strerror}") from None
    key = (path, st.st_mtime_ns, st.st_size)
    model = _cache.get(key)
    if model is None:
        try:
            model = native().Model.load(path)
        except (ValueError, RuntimeError) as e:
            raise ModelError(f"model '{path}' failed to load: {e}") from None
        _cache.clear()
        _cache[key] = model
    return model


def cached(path: str):
    """The model if it is already loaded, else None (for drawing panels without loading)."""
    for (p, *_), model in _cache.items():
        if p == path:
            return model
    return None


def describe(model) -> dict:
    info = model.info()
    tok = model.tokenizer
    return {
        "name": os.path.basename(model.path),
        "parameters": int(model.parameters),
        "megabytes": os.path.getsize(model.path) / 1e6,
        "fps": float(tok.fps),
        "joints": list(tok.joints),
        "conditions": {g: list(v) for g, v in tok.conditions.items()},
        "provenance": info.get("provenance", {}),
        "labels": info.get("conditioning_labels", {}),  # display names (model file metadata)
        # The credits its training data asks for (AIST++ is CC BY 4.0): shown in the panel.
        "credits": list(info.get("provenance", {}).get("data_credits", [])),
    }


_labels: dict = {}


def condition_labels(model) -> dict:
    """The model file's display names of conditioning values (group -> value -> {label,
    description}; {} for files without them), read once per loaded model."""
    key = id(model)
    if key not in _labels:
        _labels.clear()
        _labels[key] = (model, model.info().get("conditioning_labels", {}))
    return _labels[key][1]
