"""Conditioning values in words: what the panel's dancer, genre and music lists show (no
bpy here, so it is testable anywhere).

A model file may carry display names in its metadata (`conditioning_labels`, docs/FORMAT.md
section 5): {"genre": {"salsa": {"label": "Salsa (CMU subjects 60/61)", "description":
"..."}}}. A value without an entry, or every value of a file without them, shows its raw
name; `none` shows as "Any" unless the file names it.
"""

from __future__ import annotations

ANY = "Any"


def label(group: str, value: str, labels: dict) -> str:
    entry = (labels.get(group) or {}).get(value)
    if entry and entry.get("label"):
        return entry["label"]
    return ANY if value == "none" else value


def description(group: str, value: str, labels: dict) -> str:
    entry = (labels.get(group) or {}).get(value) or {}
    text = entry.get("description") or ""
    if value == "none" and not text:
        text = f"No {group} asked for: the model picks"
    return f"{text} ({group} token: {value})" if text else f"{group} token: {value}"


def items(group: str, values, labels: dict) -> list:
    """EnumProperty items (identifier = the token value, name, description) of a group."""
    return [(v, label(group, v, labels), description(group, v, labels)) for v in values]
