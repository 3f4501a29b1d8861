"""Checks that outputs can be written, made before the work that produces them, so that a
long run does not end with "cannot open ... for writing". One rule per kind of output (the
same rules as the CLI's, native/core/base/output_path.h):

- a file (check_output_file): its name is not a folder, and its folder exists and takes a
  new file: a uniquely named file is created there exclusively, and removed;
- a run folder (check_run_folder): an existing folder that takes new files, or one that can
  be made: the nearest existing folder above it takes new folders (tried the same way, with
  a uniquely named folder made and removed), and nothing on the way is a file.

Each raises ValueError naming the path and what is wrong.

Writing a file: every writer writes the whole file under its temporary name and only then
renames it onto its final name, so a reader never sees half a file and a failed or killed
write leaves any earlier file whole. The one temporary name (temporary_name; the native
writers use the same rule, native/core/base/output_path.h): the final name, then `.part`,
then the final name's extension again, beside it (`out.blend` -> `out.blend.part.blend`,
`model.safetensors` -> `model.safetensors.part.safetensors`, `notes` -> `notes.part`). The
extension is repeated because some writers pick the format from it (Blender's
save_as_mainfile writes only .blend names, ffmpeg and matplotlib choose the container from
it); the name starting with the final name lets a rerun find what a killed run left
(`<final>.part*`). write_via_temporary is that sequence for one file. One set of names
follows from another rule: the add-on names a run's other variations after its first BVH
file (variation_files), so when scripts/blender/generate.py hands it `out.bvh.part.bvh`, the
second variation's temporary file is `out.bvh.part.v2.bvh` (found by `out.bvh.part*` too).

Plain Python without bpy: the add-on uses it, and scripts/dancelm_tools/addon_core.py
loads this file (for dancelm_tools/output_paths.py).
"""

from __future__ import annotations

import contextlib
import itertools
import os

_probe_counter = itertools.count()


def _probe_name(folder: str) -> str:
    return os.path.join(folder, f".dancelm-write-check-{os.getpid()}-{next(_probe_counter)}")


def _takes_new_files(folder: str) -> str | None:
    """None if a new file can be made in folder, else the reason."""
    probe = _probe_name(folder)
    try:
        fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except OSError as e:
        return e.strerror or str(e)
    os.close(fd)
    os.unlink(probe)
    return None


def check_output_file(path: str | os.PathLike, what: str = "output") -> None:
    """Raises ValueError naming `path` unless a file can be written there."""
    path = os.fspath(path)
    if not path:
        raise ValueError(f"{what}: the file name is empty")
    if path.endswith(os.sep) or os.path.isdir(path):
        raise ValueError(f"cannot write {what} '{path}': it is a folder, not a file name")
    folder = os.path.dirname(path) or "."
    if not os.path.exists(folder):
        raise ValueError(f"cannot write {what} '{path}': the folder '{folder}' does not exist")
    if not os.path.isdir(folder):
        raise ValueError(f"cannot write {what} '{path}': '{folder}' is not a folder")
    reason = _takes_new_files(folder)
    if reason:
        raise ValueError(
            f"cannot write {what} '{path}': the folder '{folder}' does not take new files "
            f"({reason})"
        )


def check_output_files(paths, what: str = "output") -> None:
    """check_output_file for each of `paths` (every variation's file, say)."""
    for p in paths:
        check_output_file(p, what)


def check_run_folder(path: str | os.PathLike, what: str = "run folder") -> None:
    """Raises ValueError naming `path` unless it is a folder that takes new files or one
    that can be made. Makes nothing that stays."""
    path = os.fspath(path)
    if not path:
        raise ValueError(f"{what}: the folder name is empty")
    if os.path.exists(path):
        if not os.path.isdir(path):
            raise ValueError(f"cannot use {what} '{path}': it is a file, not a folder")
        reason = _takes_new_files(path)
        if reason:
            raise ValueError(f"cannot use {what} '{path}': it does not take new files ({reason})")
        return
    above = os.path.dirname(os.path.abspath(path))
    while not os.path.exists(above):
        above = os.path.dirname(above)
    if not os.path.isdir(above):
        raise ValueError(f"cannot make {what} '{path}': '{above}' is a file, not a folder")
    probe = _probe_name(above)
    try:
        os.mkdir(probe)
    except OSError as e:
        raise ValueError(
            f"cannot make {what} '{path}': the folder '{above}' does not take new folders "
            f"({e.strerror or e})"
        ) from None
    os.rmdir(probe)


def temporary_name(path: str | os.PathLike) -> str:
    """The name `path` is written under before it is renamed onto `path`:
    <path>.part<path's extension>."""
    path = os.fspath(path)
    return path + ".part" + os.path.splitext(path)[1]


@contextlib.contextmanager
def write_via_temporary(path: str | os.PathLike):
    """`with write_via_temporary(path) as tmp:` write the whole file to `tmp`; when the block
    ends, `tmp` is renamed onto `path`. If the block raises (or is interrupted), `tmp` is
    removed and `path` is left as it was."""
    tmp = temporary_name(path)
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.remove(tmp)
        raise
