"""Building the installable DanceLM add-on zip: the logic behind scripts/package_addon.py,
whose help says what the zip holds and how it installs (legacy add-on and 4.2+ extension)."""

from __future__ import annotations

import glob
import os
import re
import subprocess
import sys
import zipfile

from dancelm_tools import REPO, cli
from dancelm_tools.output_paths import write_via_temporary

ADDON = os.path.join(REPO, "addon", "dancelm")
DEFAULT_MODEL = os.path.join(ADDON, "models", "demo.safetensors")
# Build outputs inside the add-on folder that the zip gets from elsewhere.
SKIPPED_DIRS = {"__pycache__", "native", "wheels", "models"}


def fail(message: str):
    cli.fail("package_addon.py", message)


def native_library(build_dir: str) -> str:
    found = sorted(glob.glob(os.path.join(build_dir, "dancelm_native*.so")))
    if not found:
        fail(
            f"no dancelm_native*.so in '{build_dir}' (build the native code first: "
            "scripts/setup_env.sh, or pass --build-dir)"
        )
    return found[0]


def newest_source_mtime() -> float:
    paths = [os.path.join(REPO, "pyproject.toml"), os.path.join(REPO, "CMakeLists.txt")]
    for folder in ("native/core", "native/python"):  # native/core has a folder per layer
        paths += glob.glob(os.path.join(REPO, folder, "**", "*"), recursive=True)
    return max(os.path.getmtime(p) for p in paths)


def build_wheel(wheel_dir: str) -> str:
    """`pip wheel .` into wheel_dir, unless a wheel there is newer than every native source."""
    os.makedirs(wheel_dir, exist_ok=True)
    existing = sorted(
        glob.glob(os.path.join(wheel_dir, "dancelm_native-*.whl")), key=os.path.getmtime
    )
    if existing and os.path.getmtime(existing[-1]) > newest_source_mtime():
        return existing[-1]
    print("package_addon.py: building the native wheel (pip wheel .)", file=sys.stderr)
    done = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", wheel_dir, REPO]
    )
    if done.returncode != 0:
        fail("pip wheel . failed")
    existing = sorted(
        glob.glob(os.path.join(wheel_dir, "dancelm_native-*.whl")), key=os.path.getmtime
    )
    if not existing:
        fail(f"pip wheel . wrote no dancelm_native wheel into '{wheel_dir}'")
    return existing[-1]


def manifest_with_wheels(text: str, wheels: list) -> str:
    listed = "wheels = [" + ", ".join(f'"./wheels/{w}"' for w in wheels) + "]"
    new, count = re.subn(r"(?m)^wheels\s*=\s*\[[^\]]*\]", listed, text)
    if count != 1:
        fail("blender_manifest.toml must have exactly one 'wheels = [...]' line")
    return new


def package(out: str, build_dir: str, model: str | None, wheel: str | None) -> list:
    library = native_library(build_dir)
    entries = []  # (archive name, source path or bytes)
    for root, dirs, files in os.walk(ADDON):
        rel_root = os.path.relpath(root, ADDON)
        if rel_root == ".":
            dirs[:] = [d for d in dirs if d not in SKIPPED_DIRS]
        else:
            dirs[:] = [d for d in dirs if d != "__pycache__"]
        for f in sorted(files):
            if f.endswith((".pyc", ".pyo")):
                continue
            arc = os.path.normpath(os.path.join("dancelm", rel_root, f))
            path = os.path.join(root, f)
            if rel_root == "." and f == "blender_manifest.toml":
                with open(path, encoding="utf-8") as fh:
                    text = manifest_with_wheels(
                        fh.read(), [os.path.basename(wheel)] if wheel else []
                    )
                entries.append((arc, text.encode("utf-8")))
            else:
                entries.append((arc, path))
    entries.append((f"dancelm/native/{os.path.basename(library)}", library))
    if wheel:
        entries.append((f"dancelm/wheels/{os.path.basename(wheel)}", wheel))
    if model:
        entries.append(("dancelm/models/demo.safetensors", model))

    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    with (
        write_via_temporary(out) as partial,
        zipfile.ZipFile(partial, "w", compression=zipfile.ZIP_DEFLATED) as z,
    ):
        for arc, src in entries:
            if isinstance(src, bytes):
                z.writestr(arc, src)
            else:
                z.write(src, arc)
    return [arc for arc, _ in entries]
