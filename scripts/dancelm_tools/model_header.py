"""The metadata of a model file (docs/FORMAT.md, "Model file") read from its safetensors
header alone: the 8-byte little-endian header length, then that many bytes of JSON whose
"__metadata__" is a string -> string map. The weights are not read.

The one Python reader of that header: model_file.read_metadata (training, evaluation) and
the shot lists' checks against a model (farm.shot_list.model_vocabulary) both read through it.
Standard library only, because a farm worker checks shot lists with its own python3, which
may have neither the safetensors package nor the native module.

Errors are ValueError saying what is wrong with the header; the callers name the file.
"""

from __future__ import annotations

import json
import os
import struct

# The longest header accepted: a copy of the native reader's kMaxSafetensorsHeaderBytes
# (native/core/model/safetensors.h, dancelm_native.SAFETENSORS_MAX_HEADER_BYTES), kept because
# this module runs without the native module; tests/python/tools/test_model_header.py ties them.
MAX_HEADER_BYTES = 100 * 1024 * 1024


def read_header_metadata(path: str) -> dict:
    """The model file's "__metadata__" map (str -> str; {} when the header has none), read
    from its header only. Raises OSError when the file cannot be read, ValueError when it is
    not a safetensors file or its metadata is not a map of strings."""
    size = os.stat(path).st_size
    with open(path, "rb") as f:
        head = f.read(8)
        if len(head) != 8:
            raise ValueError("shorter than a safetensors header")
        (length,) = struct.unpack("<Q", head)
        if length > MAX_HEADER_BYTES or length + 8 > size:
            raise ValueError("its header length does not fit the file (not a safetensors file?)")
        text = f.read(length)
    try:
        header = json.loads(text)
    except ValueError as e:  # (a UnicodeDecodeError is one)
        raise ValueError(f"its header is not valid JSON (not a safetensors file?): {e}") from None
    if not isinstance(header, dict):
        raise ValueError("its header is not a JSON object (not a safetensors file?)")
    meta = header.get("__metadata__", {})
    if not isinstance(meta, dict) or not all(isinstance(v, str) for v in meta.values()):
        raise ValueError("its header's '__metadata__' is not a map of strings")
    return meta
