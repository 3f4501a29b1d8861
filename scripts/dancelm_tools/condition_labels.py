"""Display names of conditioning values: the optional model-file metadata key
`conditioning_labels` (docs/FORMAT.md, section 5), group -> value ->
{"label": "Salsa (CMU subjects 60/61)", "description": "..."}; a dancer or music entry may
also record "genres", the genre values it occurs with in the training data (the panel and the
CLI warn about combinations that never occur: a Break dancer asked for Krump).

corpus_labels() makes a corpus's labels (conditioning_labels.json in the corpus folder): the
words of each AIST++ value from its manifest, the CMU values' words from
scripts/data/cmu_conditioning_labels.json, and every dancer's and song's genres from the
train split.

check() applies the rules of the native reader (native/core/tokens/condition_labels.cpp) before a
file is written, so a writer fails with the field's name instead of leaving a model file
that does not load.
"""

from __future__ import annotations

import json
import os

# The words of the CMU values (hand-written: CMU's manifests have no display names).
CMU_WORDS = os.path.join(os.path.dirname(__file__), "..", "data", "cmu_conditioning_labels.json")
SOURCE_WORDS = {"aistpp": {"label": "AIST++", "description": "AIST++ dance motions (CC BY 4.0)"}}


def check(labels: dict, conditioning: dict) -> dict:
    """The labels, normalised to {"label", "description"} entries; raises ValueError naming
    the field when a group or value is not in `conditioning` or an entry is malformed."""
    if not isinstance(labels, dict):
        raise ValueError(
            "conditioning_labels must be a dict: group -> value -> {label, description}"
        )
    out = {}
    for group, values in labels.items():
        field = f"conditioning_labels.{group}"
        if group not in conditioning:
            raise ValueError(
                f"{field}: '{group}' is not a conditioning group "
                f"(expected one of {', '.join(sorted(conditioning))})"
            )
        if not isinstance(values, dict):
            raise ValueError(f"{field} must be a dict mapping values to {{label, description}}")
        out[group] = {}
        for value, entry in values.items():
            if value not in conditioning[group]:
                raise ValueError(
                    f"{field}.{value}: '{value}' is not a {group} value of this model "
                    f"(its values: {', '.join(conditioning[group])})"
                )
            if not isinstance(entry, dict):
                raise ValueError(f"{field}.{value} must be a dict {{label, description}}")
            label, description = entry.get("label"), entry.get("description", "")
            if not isinstance(label, str) or not label:
                raise ValueError(f"{field}.{value}.label must be a non-empty string")
            if not isinstance(description, str):
                raise ValueError(f"{field}.{value}.description must be a string")
            out[group][value] = {"label": label, "description": description}
            if "genres" in entry:
                out[group][value]["genres"] = _genres(
                    entry["genres"], group, field, value, conditioning
                )
    return out


def _genres(genres, group: str, field: str, value: str, conditioning: dict) -> list:
    where = f"{field}.{value}.genres"
    if group not in ("dancer", "music"):
        raise ValueError(f"{where}: only dancer and music values record genres")
    if not isinstance(genres, list) or not all(isinstance(g, str) for g in genres):
        raise ValueError(f"{where} must be a list of genre values")
    for g in genres:
        if g not in conditioning.get("genre", []):
            raise ValueError(f"{where}: '{g}' is not a genre value of this model")
    return list(genres)


def corpus_labels(conditioning: dict, train_items) -> dict:
    """The labels of a corpus's values (`conditioning`: group -> values); `train_items`:
    the prepare Items of the train split (their `conditions` and `words`)."""
    with open(CMU_WORDS, encoding="utf-8") as f:
        words = json.load(f)
    words.setdefault("source", {}).update(SOURCE_WORDS)
    for item in train_items:
        for group, entries in item.words.items():
            words.setdefault(group, {}).update(entries)
    genres = {}
    for item in train_items:
        genre = item.conditions.get("genre", "none")
        if genre == "none":
            continue
        for group in ("dancer", "music"):
            value = item.conditions.get(group, "none")
            if value != "none":
                genres.setdefault((group, value), set()).add(genre)
    out = {}
    for group, values in conditioning.items():
        for value in values:
            entry = dict((words.get(group) or {}).get(value) or {})
            if (group, value) in genres:
                entry["genres"] = sorted(genres[(group, value)])
                entry.setdefault("label", value)
            if entry:
                out.setdefault(group, {})[value] = entry
    return check(out, conditioning)


def load(path: str, conditioning: dict) -> dict:
    """Reads a labels file (JSON, the same layout as the metadata key) and checks it against
    a model's `conditioning`; raises ValueError naming the file and the field."""
    try:
        with open(path, encoding="utf-8") as f:
            labels = json.load(f)
    except OSError as e:
        raise ValueError(f"{path}: cannot read the conditioning labels ({e.strerror})") from None
    except json.JSONDecodeError as e:
        raise ValueError(f"{path}: not JSON ({e})") from None
    try:
        return check(labels, conditioning)
    except ValueError as e:
        raise ValueError(f"{path}: {e}") from None
