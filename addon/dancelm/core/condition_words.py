"""Conditioning values in words: what the panel's dancer, genre and music lists show (no
bpy here, so it is testable anywhere).

A model file may carry display names in its metadata (`conditioning_labels`, docs/FORMAT.md
section 5): {"genre": {"salsa": {"label": "Salsa (CMU subjects 60/61)", "description":
"..."}}}. A value without an entry, or every value of a file without them, shows its raw
name; `none` shows as "Any" unless the file names it.

A dancer or music entry may also record `genres`, the genre values it occurs with in the
training data (an AIST++ dancer or song has one): combination_warnings() says when an
animator asks for values that never occur together (a Break dancer asked for Krump), as a
warning, not a refusal. resolve() turns what an animator types (`gKR`, `d04`, `KRUMP`) into
the model's value. Both follow the native rules (native/core/tokens/condition_labels.cpp);
ALIASES is a copy of the native table because shot lists are checked without the native
module (tests/python/addon/test_condition_vocabulary.py ties the two).
"""

from __future__ import annotations

ANY = "Any"

# dancelm_native.CONDITION_ALIASES: AIST++'s genre codes and dancer ids.
ALIASES = {
    "genre": {
        "gBR": "break",
        "gHO": "house",
        "gJB": "ballet_jazz",
        "gJS": "street_jazz",
        "gKR": "krump",
        "gLH": "la_hiphop",
        "gLO": "lock",
        "gMH": "middle_hiphop",
        "gPO": "pop",
        "gWA": "waack",
    },
    "dancer": {f"d{d:02d}": f"aist_d{d:02d}" for d in range(1, 31)},
}


def resolve(group: str, typed: str, values) -> str:
    """The value of `values` that `typed` stands for: itself; else the one value equal to it
    ignoring case; else its alias (ignoring case) when that is one of `values`; else `typed`
    unchanged (for the caller to report as unknown)."""
    values = list(values)
    if typed in values:
        return typed
    same = [v for v in values if v.lower() == typed.lower()]
    if len(same) == 1:
        return same[0]
    for alias, value in sorted(ALIASES.get(group, {}).items()):
        if alias.lower() == typed.lower() and value in values:
            return value
    return typed


def _genres(labels: dict, group: str, value: str) -> list:
    return list(((labels.get(group) or {}).get(value) or {}).get("genres") or [])


def combination_warnings(labels: dict, vocabulary: dict, conditions: dict) -> list:
    """Warnings for values asked for together that never occur together in the training
    data (from the labels' `genres`); the same lines as the native CLI prints."""

    def chosen(group):
        value = conditions.get(group) or "none"
        return resolve(group, value, vocabulary[group]) if group in vocabulary else "none"

    genre = chosen("genre")
    known, out = {}, []
    for group in ("dancer", "music"):
        value = chosen(group)
        genres = _genres(labels, group, value) if value != "none" else []
        if not genres:
            continue
        known[group] = (value, genres)
        if genre != "none" and genre not in genres:
            out.append(
                f"{group} {value} is trained with genre {', '.join(genres)} only, not {genre}"
            )
    if "dancer" in known and "music" in known:
        (dancer, dg), (music, mg) = known["dancer"], known["music"]
        if not set(dg) & set(mg):
            out.append(
                f"dancer {dancer} ({', '.join(dg)}) and music {music} ({', '.join(mg)}) "
                f"never occur together"
            )
    return out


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
