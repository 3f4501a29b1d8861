"""Wrapping a message into lines no wider than a width, by any measure of text (text_fit
measures with Blender's UI font; no bpy here, so it is testable anywhere)."""

from __future__ import annotations


def _cut(word: str, width: float, measure_text) -> int:
    """Where to break a word too wide for a line: after the last '/', '_', '-' or '.' that
    fits (paths, file and bone names), else after the last character that fits."""
    cut = len(word) - 1
    while cut > 1 and measure_text(word[:cut]) > width:
        cut -= 1
    for k in range(cut, 1, -1):
        if word[k - 1] in "/_-.:":
            return k
    return cut


def wrap(text: str, width: float, measure_text) -> list:
    """Lines of `text`, split at spaces (not at no-break spaces) and inside words too wide
    for a line (see _cut), each no wider than `width` by `measure_text`."""
    lines, line = [], ""
    for word in text.split(" "):
        if not word:
            continue
        candidate = f"{line} {word}" if line else word
        if measure_text(candidate) <= width:
            line = candidate
            continue
        if line:
            lines.append(line)
        while measure_text(word) > width and len(word) > 1:
            cut = _cut(word, width, measure_text)
            lines.append(word[:cut])
            word = word[cut:]
        line = word
    if line:
        lines.append(line)
    return lines or [""]
