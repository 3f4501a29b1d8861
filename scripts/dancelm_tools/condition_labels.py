"""Display names of conditioning values: the optional model-file metadata key
`conditioning_labels` (docs/FORMAT.md, section 5), group -> value ->
{"label": "Salsa (CMU subjects 60/61)", "description": "..."}.

check() applies the rules of the native reader (native/core/tokens/condition_labels.cpp) before a
file is written, so a writer fails with the field's name instead of leaving a model file
that does not load.
"""

from __future__ import annotations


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
    return out


def load(path: str, conditioning: dict) -> dict:
    """Reads a labels file (JSON, the same layout as the metadata key) and checks it against
    a model's `conditioning`; raises ValueError naming the file and the field."""
    import json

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
