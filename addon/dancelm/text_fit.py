"""Text that fits the sidebar: measuring a label as Blender draws it and wrapping long
messages over lines (core/text_wrap), so that nothing is cut at the sidebar's default width.

Widths are in pixels at UI scale 1 and scale with the UI. Measured in Blender 3.4.1 (an
Xvfb window at 72 dpi, View3D sidebar at its default 220 px width): a full-width label
shows at most 170 px of text unclipped, one inside a box 158, one with an icon 142.
LABEL_MARGIN keeps 2 px spare.
"""

from __future__ import annotations

from .core.text_wrap import wrap

UI_TEXT_POINTS = 11  # Blender's default UI font size (UI_DEFAULT_TEXT_POINTS)
SIDEBAR_WIDTH = 220  # the View3D sidebar's default width (UI_SIDEBAR_PANEL_WIDTH)
LABEL_MARGIN = 52  # region width minus the text a full-width label shows
BOX_INSET = 12  # what a box takes from its labels' width
ICON_WIDTH = 28  # what an icon takes from a label's text


def ui_scale(context=None) -> float:
    import bpy

    prefs = (context or bpy.context).preferences
    return float(getattr(prefs.system, "ui_scale", prefs.view.ui_scale) or 1.0)


def measure(text: str, scale: float = 1.0) -> float:
    """Width in pixels of `text` in Blender's UI font at `scale` (blf, font 0)."""
    import blf

    try:
        blf.size(0, UI_TEXT_POINTS * scale)
    except TypeError:  # Blender before 4.0 takes a dpi
        blf.size(0, UI_TEXT_POINTS * scale, 72)
    return float(blf.dimensions(0, text)[0])


def label_width(context, inset: float = 0.0, icon: bool = False) -> float:
    """Text width a label shows unclipped in the region being drawn (the default sidebar
    width where there is none, e.g. headless)."""
    scale = ui_scale(context)
    region = getattr(context, "region", None)
    width = (
        region.width
        if region is not None and region.type == "UI" and region.width > 1
        else SIDEBAR_WIDTH * scale
    )
    return width - (LABEL_MARGIN + inset + (ICON_WIDTH if icon else 0)) * scale


def wrapped_label(layout, context, text: str, icon: str = "NONE", inset: float = 0.0) -> int:
    """Draws `text` as labels of one line each, the first with `icon`, the others indented
    under it; returns the number of lines."""
    scale = ui_scale(context)
    lines = wrap(text, label_width(context, inset, icon != "NONE"), lambda t: measure(t, scale))
    col = layout.column(align=True)
    for k, line in enumerate(lines):
        if icon == "NONE":
            col.label(text=line)
        else:
            col.label(text=line, icon=icon if k == 0 else "BLANK1")
    return len(lines)
