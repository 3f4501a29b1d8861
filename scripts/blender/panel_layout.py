"""Draws a panel into a recording layout instead of Blender's UILayout: what it shows (labels,
properties, operator buttons with their properties) and, by a model of Blender's sidebar
layout, the width each text gets at the sidebar's default width. Used by
sidebar_screenshots.py (the button to click and its properties) and by the sidebar tests
(tests/blender/scenarios, through their common.py). Runs inside Blender."""

from __future__ import annotations

import bpy

# Measured in Blender 3.4.1 in an Xvfb window at 72 dpi (UI scale 1), View3D sidebar at its
# default 220 px: the widest text (px, blf font 0 at 11 pt) each kind of item shows
# unclipped. A plain label 170 (in a sub-panel too), one in a box 158, one with an icon
# 142; a checkbox's text 146; a button's 165 (147 with an icon); a drop-down's 148; a
# search field's (bone or object: an icon and a clear button) 117; a label beside an icon
# button 145; a checkbox behind an unembossed disclosure triangle 130; of two buttons in a
# row, each gets half. They fit one model: the layout is 180 px wide, a box takes 12, and
# each item adds to its text the overhead below. A row shares its width as Blender's row
# layout does (ui_litem_layout_row): in proportion to each item's estimated width, which
# for an item with text is 10 UI units whatever the text (UI_UNIT_X * 10 in
# ui_text_icon_width), for an icon-only button 1.5, for an unembossed icon 1. Editable
# fields (search, text) are marked: their value may scroll.
SIDEBAR_WIDTH = 220
LAYOUT_WIDTH = 180
BOX_INSET = 12
OVERHEAD = {
    "label": 10,
    "checkbox": 34,
    "button": 15,
    "dropdown": 32,
    "number": 30,
    "text": 20,
    "search": 63,
}
ICON = {
    "label": 28,
    "checkbox": 0,
    "button": 18,
    "dropdown": 18,
    "number": 0,
    "text": 18,
    "search": 0,
}
FIELDS = ("search", "text")
UNIT = 20  # UI_UNIT_X at UI scale 1
TEXT_ESTIMATE = 10 * UNIT  # what a row's layout reckons an item with text needs
ICON_ONLY = 1.5 * UNIT  # ... an icon-only button or label
ICON_ONLY_UNEMBOSSED = (
    1 * UNIT
)  # ... an icon-only toggle drawn without emboss (a disclosure triangle)
ROW_GAP = 4  # between the items of a row that is not aligned


def text_width(text: str) -> float:
    """Width of `text` in pixels in Blender's UI font at the default UI scale (11 pt)."""
    import blf

    try:
        blf.size(0, 11)
    except TypeError:  # Blender before 4.0 takes a dpi
        blf.size(0, 11, 72)
    return float(blf.dimensions(0, text)[0])


class _Item:
    """A drawn item: the width its text needs (`need`) and what a row reckons it needs
    (`estimate`); `fixed`: an icon-only item's estimate."""

    def __init__(self, kind, text, icon=False, fixed=None, where=""):
        self.kind, self.text, self.icon, self.fixed, self.where = kind, text, icon, fixed, where
        self.need = (
            fixed
            if fixed is not None
            else text_width(text) + OVERHEAD[kind] + (ICON[kind] if icon else 0)
        )
        self.estimate = fixed if fixed is not None else TEXT_ESTIMATE


class Recorder:
    """Stands in for a UILayout: records labels (and their icons), props (with the text shown)
    and operator buttons, so a test can read what a panel draws, and lays them out with the
    model above so that fits() can tell which texts would be cut at the sidebar's default
    width."""

    def __init__(self, log, kind="column", factor=0.5, columns=1, inset=0):
        self.log = log
        self.kind, self.factor, self.columns, self.inset = kind, factor, columns, inset
        self.children = []
        self.enabled = True
        self.scale_y = 1.0
        self.scale_x = 1.0
        self.ui_units_x = 0
        self.alignment = "EXPAND"
        self.use_property_split = False
        self.use_property_decorate = False
        self.align = False

    def _add(self, child):
        self.children.append(child)
        return child

    def row(self, align=False, **k):
        r = self._add(Recorder(self.log, "row"))
        r.align = align
        return r

    def column(self, align=False, **k):
        return self._add(Recorder(self.log, "column"))

    def box(self):
        return self._add(Recorder(self.log, "column", inset=BOX_INSET))

    def split(self, factor=0.5, align=False):
        return self._add(Recorder(self.log, "split", factor=factor))

    def grid_flow(self, columns=0, **k):
        return self._add(Recorder(self.log, "grid", columns=max(1, columns)))

    column_flow = grid_flow

    def separator(self, **k):
        pass

    def label(self, text="", icon="NONE", **k):
        self.log["labels"].append(text)
        self.log["label_icons"].append([text, icon or "NONE"])
        has_icon = icon not in ("NONE", "")
        self._add(
            _Item(
                "label",
                text,
                has_icon,
                fixed=ICON_ONLY if not text and has_icon else None,
                where=f"label '{text}'",
            )
            if (text or has_icon)
            else _Item("label", "", fixed=0)
        )

    def prop(
        self,
        data,
        name,
        text=None,
        icon="NONE",
        toggle=None,
        emboss=True,
        slider=False,
        expand=False,
        **k,
    ):
        self.log["props"].append(name)
        rna = data.bl_rna.properties[name]
        shown = rna.name if text is None else text
        has_icon = icon not in ("NONE", "")
        where = f"prop {name} '{shown}'"
        if rna.type == "BOOLEAN":
            if not shown:
                self._add(
                    _Item(
                        "button",
                        "",
                        fixed=ICON_ONLY if emboss else ICON_ONLY_UNEMBOSSED,
                        where=where,
                    )
                )
            else:
                self._add(
                    _Item(
                        "button" if toggle else "checkbox",
                        shown,
                        has_icon and bool(toggle),
                        where=where,
                    )
                )
        elif rna.type == "ENUM" and not expand:
            value = getattr(data, name)
            item = (
                bpy.types.UILayout.enum_item_name(data, name, value) if value else ""
            )  # dynamic items too
            target = self
            if shown:  # the name beside the drop-down
                target = self._add(Recorder(self.log, "row"))
                target.align = True
                target._add(_Item("label", shown, where=where + " (its name)"))
            target._add(_Item("dropdown", item, has_icon, where=where + f" = '{item}'"))
        elif rna.type in ("INT", "FLOAT"):
            value = getattr(data, name)
            value = str(value) if rna.type == "INT" else f"{value:.{max(0, rna.precision)}f}"
            self._add(_Item("number", (shown + " " + value) if shown else value, where=where))
        elif rna.type == "POINTER":
            value = getattr(data, name)
            self._add(
                _Item(
                    "search",
                    getattr(value, "name", "") if value is not None else "",
                    True,
                    where=where,
                )
            )
        else:
            value = str(getattr(data, name))
            self._add(_Item("text", value or shown, has_icon, where=where))

    def prop_search(self, data, name, search_data, search_name, text=None, icon="NONE", **k):
        self.log["searches"].append([getattr(data, "joint", name), getattr(data, name)])
        self._add(
            _Item(
                "search", str(getattr(data, name)), icon not in ("NONE", ""), where=f"search {name}"
            )
        )

    def operator(self, idname, text=None, icon="NONE", **k):
        props = OperatorProps(idname)
        self.log["operators"].append(props)
        shown = props.label if text is None else text
        has_icon = icon not in ("NONE", "")
        self._add(
            _Item(
                "button",
                shown,
                has_icon,
                fixed=ICON_ONLY if not shown else None,
                where=f"operator {idname} '{shown}'",
            )
        )
        return props

    if "progress" in bpy.types.UILayout.bl_rna.functions:  # Blender 4.0+

        def progress(self, factor=0.0, type="BAR", text=""):
            self.log["progress"].append({"factor": float(factor), "text": text})
            self._add(_Item("button", text, where=f"progress '{text}'"))

    # --- layout ---------------------------------------------------------------------------
    @property
    def estimate(self) -> float:
        estimates = [c.estimate for c in self.children]
        if not estimates:
            return 0.0
        return sum(estimates) if self.kind == "row" else max(estimates)

    def fits(self, width: float, out: list) -> list:
        """Appends {where, text, need, width} for every text item, as laid out in `width`."""
        width -= self.inset
        if self.kind == "row":
            items = [c for c in self.children if c.estimate > 0]
            rest = width - (0 if self.align else ROW_GAP * (len(items) - 1))
            total = sum(c.estimate for c in items)
            pairs = [(c, rest * c.estimate / total) for c in items]
        elif self.kind == "split":
            n = len(self.children)
            widths = [width * self.factor] + [width * (1 - self.factor) / max(1, n - 1)] * (n - 1)
            pairs = list(zip(self.children, widths))
        elif self.kind == "grid":
            pairs = [(c, width / self.columns) for c in self.children]
        else:
            pairs = [(c, width) for c in self.children]
        for child, w in pairs:
            if isinstance(child, _Item):
                if child.text:
                    out.append(
                        {
                            "where": child.where,
                            "text": child.text,
                            "need": round(child.need, 1),
                            "width": round(w, 1),
                            "cut": child.need > w + 1e-6,
                            "field": child.kind in FIELDS,
                        }
                    )
            else:
                child.fits(w, out)
        return out


class OperatorProps:
    """An operator button's properties, refusing names the operator does not have."""

    def __init__(self, idname):
        module, name = idname.split(".")
        rna = getattr(getattr(bpy.ops, module), name).get_rna_type()
        object.__setattr__(self, "idname", idname)
        object.__setattr__(self, "label", rna.name)
        object.__setattr__(self, "values", {})
        object.__setattr__(self, "_names", set(rna.properties.keys()))

    def __setattr__(self, name, value):
        if name not in self._names:
            raise AttributeError(f"{self.idname} has no property '{name}'")
        self.values[name] = value


def draw_panel(panel_class, context=None) -> dict:
    """What a panel's draw() puts on a recording layout ("label_icons": each label's text and
    icon); "texts" has every text with the width it needs and gets at the sidebar's default
    width ("cut": it would not fit)."""
    log = {
        "labels": [],
        "label_icons": [],
        "props": [],
        "searches": [],
        "operators": [],
        "progress": [],
    }
    root = Recorder(log)
    panel_class.draw(type("PanelSelf", (), {"layout": root})(), context or bpy.context)
    log["texts"] = root.fits(LAYOUT_WIDTH, [])
    return log


def button(log, idname: str) -> dict:
    """The properties of the first button of operator `idname` a drawn panel has."""
    for op in log["operators"]:
        if op.idname == idname:
            return op.values
    raise KeyError(
        f"the panel has no {idname} button (it has {[o.idname for o in log['operators']]})"
    )
