"""The dancelm model file: one .safetensors file (docs/FORMAT.md, section "Model file").

Tensors: the network's state_dict, float32 or (an option) float16: the flat GPT's
(model.py names; the output layer is tied to `transformer.wte.weight` and not
stored twice) or the frame-level model's (frame_model.py names).
`__metadata__` (a string -> string map):

    format          "dancelm-model"
    format_version  "3" (version 1 files, flat GPTs without an architecture, and version 2
                    files, without the fields of version 3, still load)
    tokenizer       the tokenizer spec, in TokenizerSpec::to_json form
    model_config    JSON: architecture ("gpt" or "frame") and its sizes: vocab_size,
                    block_size, n_layer, n_head, n_embd for gpt; FrameConfig's fields for
                    frame
    conditioning    JSON: group -> list of values (the tokenizer's conditioning vocabulary)
    provenance      JSON: free-form facts about how the weights came to be (data, steps,
                    bits_per_frame, seed, created, ...)
    conditioning_labels  (optional) JSON: group -> value -> {"label", "description"},
                    display names of conditioning values (condition_labels.py)
    sampling_defaults  (optional, version 3) JSON: {"guidance": s}, the guidance scale the
                    trainer recommends (1: none; a flat GPT's must be 1)

The native reader (native/core/model/model_file.cpp) checks all of this; `read_model_file` here
checks the same things that Python needs.
"""

from __future__ import annotations

import json
import os

import torch
from safetensors import SafetensorError, safe_open
from safetensors.torch import save_file

from dancelm_tools import condition_labels
from dancelm_tools.frame_model import FrameConfig, FrameLM
from dancelm_tools.model import GPT, GPTConfig
from dancelm_tools.model_header import read_header_metadata
from dancelm_tools.output_paths import write_via_temporary

FORMAT_NAME = "dancelm-model"
FORMAT_VERSION = 3
MODEL_CONFIG_FIELDS = ("vocab_size", "block_size", "n_layer", "n_head", "n_embd")
STORAGE_DTYPES = {"float32": torch.float32, "float16": torch.float16}


def model_config_of(model) -> dict:
    """The `model_config` metadata of a network (training-only fields left out)."""
    if isinstance(model, FrameLM):
        cfg = model.config.to_dict()
        cfg.pop("dropout")
        return cfg
    return {"architecture": "gpt", **{k: getattr(model.config, k) for k in MODEL_CONFIG_FIELDS}}


def network_for(model_config: dict, tokenizer_spec: dict | None = None):
    """An untrained network for a `model_config` (either architecture); the tokenizer spec
    says whether the first channels are contact channels."""
    cfg = dict(model_config)
    arch = cfg.pop("architecture", "gpt")
    contact = bool((tokenizer_spec or {}).get("contact_channels", False))
    if arch == "frame":
        return FrameLM(
            FrameConfig.from_dict({"architecture": "frame", **cfg}),
            contact_channels=2 if contact else 0,
        )
    if contact:
        raise ValueError("a tokenizer with contact channels needs the frame-level architecture")
    if arch != "gpt":
        raise ValueError(f"model_config: unknown architecture {arch!r} (expected 'gpt' or 'frame')")
    return GPT(GPTConfig.from_dict(cfg))


def conditioning_of(tokenizer_spec: dict) -> dict:
    """The conditioning vocabulary (group -> values) of a tokenizer spec."""
    return {group: list(values) for group, values in tokenizer_spec.get("conditions", {}).items()}


class ModelWriteError(OSError):
    """Writing a model file failed (a full disk, a folder that cannot be written): the
    message names the file, and the previous file under that name is left as it was."""


def check_sampling_defaults(defaults: dict, architecture: str, what: str) -> dict:
    """The `sampling_defaults` object, checked: guidance a number within its limits (1 for a
    flat GPT). Raises ValueError naming `what` and the field."""
    import dancelm_native

    if not isinstance(defaults, dict):
        raise ValueError(f"{what}: sampling_defaults must be a JSON object")
    # The guidance limits of the native sampling settings (docs/FORMAT.md 5).
    setting = {s["name"]: s for s in dancelm_native.SAMPLING_SETTINGS}["guidance"]
    low, high = setting["min"], setting["max"]
    g = defaults.get("guidance", 1.0)
    if isinstance(g, bool) or not isinstance(g, (int, float)) or not (low <= g <= high):
        raise ValueError(
            f"{what}: sampling_defaults.guidance must be a number from {low:g} to "
            f"{high:g}, got {g!r}"
        )
    if architecture != "frame" and g != 1:
        raise ValueError(f"{what}: sampling_defaults.guidance must be 1 for a flat GPT, got {g}")
    return defaults


def write_model_file(
    path: str,
    model,
    tokenizer_spec_json: str,
    provenance: dict | None = None,
    conditioning_labels: dict | None = None,
    dtype: str = "float32",
    sampling_defaults: dict | None = None,
) -> None:
    """Writes `model` (GPT or FrameLM) with its tokenizer spec to `path` through a temporary
    file renamed into place, so a run killed while writing leaves any earlier file whole.
    dtype "float16" halves the file (the native reader widens to float32 on load).
    conditioning_labels: optional display names of conditioning values (the sidebar's words).
    sampling_defaults: optional {"guidance": s}, the recommended guidance scale.
    Raises ModelWriteError naming `path` when the write fails."""
    if dtype not in STORAGE_DTYPES:
        raise ValueError(f"storage dtype must be one of {sorted(STORAGE_DTYPES)}, got {dtype!r}")
    spec = json.loads(tokenizer_spec_json)
    cfg = model_config_of(model)
    if spec.get("contact_channels") and cfg["architecture"] != "frame":
        raise ValueError(f"{path}: a tokenizer with contact channels needs a frame-level model")
    metadata = {
        "format": FORMAT_NAME,
        "format_version": str(FORMAT_VERSION),
        "tokenizer": tokenizer_spec_json,
        "model_config": json.dumps(cfg),
        "conditioning": json.dumps(conditioning_of(spec)),
        "provenance": json.dumps(provenance or {}, sort_keys=True),
    }
    if sampling_defaults is not None:
        metadata["sampling_defaults"] = json.dumps(
            check_sampling_defaults(sampling_defaults, cfg["architecture"], path)
        )
    if conditioning_labels is not None:
        metadata["conditioning_labels"] = json.dumps(
            condition_labels.check(conditioning_labels, conditioning_of(spec))
        )
    tensors = {
        name: t.detach().to(STORAGE_DTYPES[dtype]).contiguous().clone()
        for name, t in model.state_dict().items()
    }
    try:
        with write_via_temporary(path) as tmp:
            save_file(tensors, tmp, metadata=metadata)
            # safetensors creates the file private (0600); a model file is shared: an
            # add-on's model folder may be installed by one user and read by another.
            os.chmod(tmp, 0o644)
    except (OSError, SafetensorError) as e:  # SafetensorError: "I/O error: No space left ..."
        raise ModelWriteError(
            f"{path}: cannot write the model file: {getattr(e, 'strerror', None) or e}"
        ) from None


def read_metadata(path: str) -> dict:
    """The parsed metadata of a model file: format_version (int), tokenizer (the JSON text),
    tokenizer_spec (parsed), model_config (dict), conditioning, provenance,
    sampling_defaults (dict; {"guidance": 1.0} when absent)."""
    try:
        meta = read_header_metadata(path)
    except ValueError as e:
        raise ValueError(f"{path}: {e}") from None
    if meta.get("format") != FORMAT_NAME:
        raise ValueError(
            f"{path}: not a dancelm model file (metadata 'format' is "
            f"{meta.get('format')!r}, expected {FORMAT_NAME!r})"
        )
    try:
        version = int(meta.get("format_version", ""))
    except ValueError:
        raise ValueError(f"{path}: metadata 'format_version' is not an integer") from None
    if version > FORMAT_VERSION:
        raise ValueError(
            f"{path}: format version {version} is newer than this reader "
            f"({FORMAT_VERSION}); update dancelm"
        )
    out = {"format_version": version, "tokenizer": meta.get("tokenizer", "")}
    for key in ("tokenizer", "model_config", "conditioning", "provenance"):
        if key not in meta:
            raise ValueError(f"{path}: metadata lacks '{key}'")
        try:
            out[key if key != "tokenizer" else "tokenizer_spec"] = json.loads(meta[key])
        except json.JSONDecodeError as e:
            raise ValueError(f"{path}: metadata '{key}' is not valid JSON: {e}") from None
    out["sampling_defaults"] = {"guidance": 1.0}
    if "sampling_defaults" in meta:
        try:
            defaults = json.loads(meta["sampling_defaults"])
        except json.JSONDecodeError as e:
            raise ValueError(
                f"{path}: metadata 'sampling_defaults' is not valid JSON: {e}"
            ) from None
        arch = out["model_config"].get("architecture", "gpt")
        out["sampling_defaults"] = {
            **out["sampling_defaults"],
            **check_sampling_defaults(defaults, arch, path),
        }
    if version < 3:
        new = [
            k
            for k in ("frame_conditions", "beat_inputs", "contact_head")
            if k in out["model_config"]
        ]
        if "sampling_defaults" in meta:
            new.append("sampling_defaults")
        if out["tokenizer_spec"].get("version", 1) >= 2:
            new.append("tokenizer spec version 2")
        if new:
            raise ValueError(
                f"{path}: format version {version} has no {', '.join(new)} (they came with "
                f"format version 3)"
            )
    return out


def read_model_file(path: str):
    """(model in eval mode: a GPT or a FrameLM, metadata as read_metadata returns it)."""
    meta = read_metadata(path)
    try:
        model = network_for(meta["model_config"], meta["tokenizer_spec"])
    except ValueError as e:
        raise ValueError(f"{path}: {e}") from None
    state = {}
    with safe_open(path, framework="pt") as f:
        for name in f.keys():
            state[name] = f.get_tensor(name).to(torch.float32)
    missing, unexpected = model.load_state_dict(state, strict=False)
    if missing or unexpected:
        raise ValueError(
            f"{path}: tensors missing {sorted(missing)}, unexpected {sorted(unexpected)}"
        )
    model.eval()
    return model, meta
