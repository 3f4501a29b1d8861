"""A prepared corpus folder (docs/TRAINING.md, "Corpus folder"): reading it back (Corpus:
tokens and beats (docs/FORMAT.md section 3.1) memory-mapped, the index, the native
tokenizer) and replacing its files all or nothing.
scripts/prepare_data.py (dancelm_tools.prepare) writes it; training and evaluation read it.
"""

from __future__ import annotations

import json
import os

import numpy as np

import dancelm_native
from dancelm_tools.output_paths import temporary_name

CORPUS_FORMAT = "dancelm-corpus"
# Version 2 added the beats (beats.f32) and the conditioning labels; version 1 still loads
# (every frame no beat).
CORPUS_VERSION = 2
TOKENS_FILE = "tokens.u16"
BEATS_FILE = "beats.f32"  # per clip per frame (bpm, phase), float32; (0, 0): no beat
LABELS_FILE = "conditioning_labels.json"
INDEX_FILE = "index.json"
SPEC_FILE = "tokenizer.json"
SPLITS = ("train", "val", "test")


class DataError(ValueError):
    """Bad data-preparation input; the message names the file."""


# ----------------------------------------------------------------------------- writing


def _stage(path: str, write) -> str:
    """Writes a file's new content in full under its temporary name beside `path`; returns
    that name (renamed by the caller once every file is staged). A failed write (a full
    disk) is a DataError naming the file."""
    tmp = temporary_name(path)
    try:
        with open(tmp, "wb") as f:
            write(f)
    except BaseException as e:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(e, OSError):
            raise DataError(f"{path}: cannot write: {e.strerror or e}") from None
        raise
    return tmp


def write_corpus_files(out_dir: str, files: dict) -> None:
    """Replaces the corpus files (name -> writer) all or nothing, the index last.

    Every file is first written in full under a temporary name; only then is the old index
    removed and the files moved into place. A run killed while writing leaves the previous
    corpus as it was; one killed in the instant of the moves leaves no index (Corpus then
    refuses the folder), never an index beside tokens it does not describe."""
    staged = {}
    try:
        for name, write in files.items():
            staged[name] = _stage(os.path.join(out_dir, name), write)
        index = os.path.join(out_dir, INDEX_FILE)
        if os.path.exists(index):
            os.unlink(index)
        for name in sorted(staged, key=lambda n: n == INDEX_FILE):
            os.replace(staged.pop(name), os.path.join(out_dir, name))
    except BaseException:
        for tmp in staged.values():
            if os.path.exists(tmp):
                os.unlink(tmp)
        raise


# ----------------------------------------------------------------------------- reading back


class Corpus:
    """A prepared corpus: tokens memory-mapped, the index, and the native tokenizer."""

    def __init__(self, folder: str):
        self.folder = folder
        index_path = os.path.join(folder, INDEX_FILE)
        try:
            with open(index_path, encoding="utf-8") as f:
                self.index = json.load(f)
        except OSError as e:
            raise DataError(
                f"{index_path}: cannot read the corpus index: {e.strerror or e}"
            ) from None
        except json.JSONDecodeError as e:
            raise DataError(f"{index_path}: not valid JSON: {e}") from None
        if self.index.get("format") != CORPUS_FORMAT:
            raise DataError(f"{index_path}: not a dancelm corpus index")
        with open(os.path.join(folder, self.index["tokenizer_file"]), encoding="utf-8") as f:
            self.spec_json = f.read()
        self.tokenizer = dancelm_native.Tokenizer(self.spec_json)
        tokens_path = os.path.join(folder, self.index["tokens_file"])
        expected = self.index["total_tokens"] * 2
        if os.path.getsize(tokens_path) != expected:
            raise DataError(
                f"{tokens_path}: {os.path.getsize(tokens_path)} bytes, the index says {expected}"
            )
        self.tokens = (
            np.memmap(tokens_path, dtype="<u2", mode="r") if expected else np.zeros(0, np.uint16)
        )
        self.clips = self.index["clips"]
        self.beats_array = self._beats()

    def _beats(self) -> np.ndarray | None:
        """(all frames, 2) float32 of beats.f32, None for a version 1 corpus."""
        name = self.index.get("beats_file")
        if not name:
            return None
        path = os.path.join(self.folder, name)
        frames = sum(c["frames"] for c in self.clips)
        if not os.path.exists(path) or os.path.getsize(path) != frames * 8:
            size = os.path.getsize(path) if os.path.exists(path) else "no"
            raise DataError(
                f"{path}: {size} bytes, the index's {frames} frames need {frames * 8} "
                f"(two float32 a frame)"
            )
        if not frames:
            return np.zeros((0, 2), np.float32)
        return np.memmap(path, dtype="<f4", mode="r").reshape(frames, 2)

    def split(self, name: str) -> list[dict]:
        return [c for c in self.clips if c["split"] == name]

    def sequence(self, clip: dict) -> np.ndarray:
        """The clip's whole token sequence (int64)."""
        return np.asarray(
            self.tokens[clip["offset"] : clip["offset"] + clip["length"]], dtype=np.int64
        )

    def beats(self, clip: dict) -> np.ndarray:
        """(frames, 2) float32 of the clip: per frame (bpm, phase in [0, 1)), both 0 where it
        has no beat (every frame of a clip without music, and of a version 1 corpus)."""
        if self.beats_array is None:
            return np.zeros((clip["frames"], 2), np.float32)
        first = clip["beat_offset"]
        return np.asarray(self.beats_array[first : first + clip["frames"]])

    def frame_bins(self, clip: dict) -> np.ndarray:
        """(frames, channels) bin ids of a clip."""
        seq = self.sequence(clip)[self.tokenizer.prefix_length :]
        tpf = self.tokenizer.tokens_per_frame
        return seq[: clip["frames"] * tpf].reshape(clip["frames"], tpf)[:, :-1]


def load_corpus(folder: str) -> Corpus:
    return Corpus(folder)
