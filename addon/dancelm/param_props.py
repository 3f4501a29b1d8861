"""Blender properties made from the generation parameters (core/params), for the panel's
settings (hard limits: the sidebar cannot leave them) and the operator (the same limits as
soft ones: a script's value outside them reaches the native module, whose error is reported,
instead of being clamped silently)."""

from __future__ import annotations

import bpy

from .core.params import PARAMS


def make(param, hard_limits: bool):
    """An IntProperty, FloatProperty or BoolProperty for `param`."""
    options = {"name": param.label, "description": param.description, "default": param.default}
    if param.type is bool:
        return bpy.props.BoolProperty(**options)
    prefix = "" if hard_limits else "soft_"
    if param.soft_max is not None:  # the slider's end; the operator's soft_max is its limit
        options["soft_max"] = param.soft_max
    if param.min is not None:
        options[prefix + "min"] = param.min
    if param.max is not None:
        options[prefix + "max"] = param.max
    if param.type is int:
        return bpy.props.IntProperty(**options)
    return bpy.props.FloatProperty(**options)


def annotations(hard_limits: bool, names=None) -> dict:
    """{name: property} of the parameters (all, or those named), for a class's annotations."""
    return {p.name: make(p, hard_limits) for p in PARAMS if names is None or p.name in names}
