"""The dancelm model file: one .safetensors file (docs/FORMAT.md, section "Model file").

Tensors: the GPT's state_dict (scripts/model.py names, float32; the output layer is tied
to `transformer.wte.weight` and not stored twice). `__metadata__` (a string -> string map):

    format          "dancelm-model"
    format_version  "1"
    tokenizer       the tokenizer spec, in TokenizerSpec::to_json form
    model_config    JSON: vocab_size, block_size, n_layer, n_head, n_embd
    conditioning    JSON: group -> list of values (the tokenizer's conditioning vocabulary)
    provenance      JSON: free-form facts about how the weights came to be (data, steps,
                    bits_per_frame, seed, created, ...)

The native reader (native/core/model_file.cpp) checks all of this; `read_model_file` here
checks the same things that Python needs.
"""
from __future__ import annotations

import json
import os
import tempfile

import torch
from safetensors import SafetensorError, safe_open
from safetensors.torch import save_file

from model import GPT, GPTConfig

FORMAT_NAME = "dancelm-model"
FORMAT_VERSION = 1
MODEL_CONFIG_FIELDS = ("vocab_size", "block_size", "n_layer", "n_head", "n_embd")


def conditioning_of(tokenizer_spec: dict) -> dict:
    """The conditioning vocabulary (group -> values) of a tokenizer spec."""
    return {group: list(values) for group, values in tokenizer_spec.get("conditions", {}).items()}


class ModelWriteError(OSError):
    """Writing a model file failed (a full disk, a folder that cannot be written): the
    message names the file, and the previous file under that name is left as it was."""


def write_model_file(path: str, model: GPT, tokenizer_spec_json: str,
                     provenance: dict | None = None) -> None:
    """Writes `model` with its tokenizer spec to `path` through a temporary file renamed
    into place, so a run killed while writing leaves any earlier file whole. Raises
    ModelWriteError naming `path` when the write fails."""
    spec = json.loads(tokenizer_spec_json)
    cfg = {k: getattr(model.config, k) for k in MODEL_CONFIG_FIELDS}
    metadata = {
        "format": FORMAT_NAME,
        "format_version": str(FORMAT_VERSION),
        "tokenizer": tokenizer_spec_json,
        "model_config": json.dumps(cfg),
        "conditioning": json.dumps(conditioning_of(spec)),
        "provenance": json.dumps(provenance or {}, sort_keys=True),
    }
    tensors = {name: t.detach().to(torch.float32).contiguous().clone()
               for name, t in model.state_dict().items()}
    directory = os.path.dirname(os.path.abspath(path))
    try:
        fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=".safetensors", dir=directory)
    except OSError as e:
        raise ModelWriteError(f"{path}: cannot write the model file: {e.strerror or e}") from None
    os.close(fd)
    try:
        save_file(tensors, tmp, metadata=metadata)
        os.replace(tmp, path)
    except BaseException as e:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(e, (OSError, SafetensorError)):  # SafetensorError: "I/O error: No space left ..."
            raise ModelWriteError(f"{path}: cannot write the model file: {getattr(e, 'strerror', None) or e}") from None
        raise


def read_metadata(path: str) -> dict:
    """The parsed metadata of a model file: format_version (int), tokenizer (the JSON text),
    tokenizer_spec (parsed), model_config (dict), conditioning, provenance."""
    with safe_open(path, framework="pt") as f:
        meta = f.metadata() or {}
    if meta.get("format") != FORMAT_NAME:
        raise ValueError(f"{path}: not a dancelm model file (metadata 'format' is "
                         f"{meta.get('format')!r}, expected {FORMAT_NAME!r})")
    try:
        version = int(meta.get("format_version", ""))
    except ValueError:
        raise ValueError(f"{path}: metadata 'format_version' is not an integer") from None
    if version > FORMAT_VERSION:
        raise ValueError(f"{path}: format version {version} is newer than this reader "
                         f"({FORMAT_VERSION}); update dancelm")
    out = {"format_version": version, "tokenizer": meta.get("tokenizer", "")}
    for key in ("tokenizer", "model_config", "conditioning", "provenance"):
        if key not in meta:
            raise ValueError(f"{path}: metadata lacks '{key}'")
        try:
            out[key if key != "tokenizer" else "tokenizer_spec"] = json.loads(meta[key])
        except json.JSONDecodeError as e:
            raise ValueError(f"{path}: metadata '{key}' is not valid JSON: {e}") from None
    return out


def read_model_file(path: str) -> tuple[GPT, dict]:
    """(model in eval mode, metadata as read_metadata returns it)."""
    meta = read_metadata(path)
    config = GPTConfig.from_dict(meta["model_config"])
    model = GPT(config)
    state = {}
    with safe_open(path, framework="pt") as f:
        for name in f.keys():
            state[name] = f.get_tensor(name)
    missing, unexpected = model.load_state_dict(state, strict=False)
    if missing or unexpected:
        raise ValueError(f"{path}: tensors missing {sorted(missing)}, unexpected "
                         f"{sorted(unexpected)}")
    model.eval()
    return model, meta
