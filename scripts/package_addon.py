"""Builds the installable DanceLM add-on zip.

    package_addon.py --out dist/dancelm-addon.zip [--build-dir build] [--model FILE | --no-model]
                     [--wheel FILE | --build-wheel | --no-wheel]

The zip holds one folder, dancelm/, which installs both ways:
- Blender 3.4-4.x "Install add-on" (legacy, bl_info): the native module is the built
  dancelm_native*.so copied into dancelm/native/;
- Blender 4.2+ extensions (blender_manifest.toml, which may sit one folder deep): the
  native module's wheel (from `pip wheel .` on the repository's pyproject.toml) goes under
  dancelm/wheels/ and the zipped manifest lists it.
The demo model (addon/dancelm/models/demo.safetensors, or --model) goes into
dancelm/models/demo.safetensors. The zip is written to a temporary name, then renamed.
"""
from __future__ import annotations

import argparse
import glob
import os
import re
import subprocess
import sys
import zipfile

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ADDON = os.path.join(REPO, "addon", "dancelm")
DEFAULT_MODEL = os.path.join(ADDON, "models", "demo.safetensors")
# Build outputs inside the add-on folder that the zip gets from elsewhere.
SKIPPED_DIRS = {"__pycache__", "native", "wheels", "models"}


def fail(message: str):
    print(f"package_addon.py: error: {message}", file=sys.stderr)
    sys.exit(2)


def native_library(build_dir: str) -> str:
    found = sorted(glob.glob(os.path.join(build_dir, "dancelm_native*.so")))
    if not found:
        fail(f"no dancelm_native*.so in '{build_dir}' (build the native code first: scripts/setup_env.sh, "
             "or pass --build-dir)")
    return found[0]


def newest_source_mtime() -> float:
    paths = [os.path.join(REPO, "pyproject.toml"), os.path.join(REPO, "CMakeLists.txt")]
    for folder in ("native/core", "native/python"):  # native/core has a folder per layer
        paths += glob.glob(os.path.join(REPO, folder, "**", "*"), recursive=True)
    return max(os.path.getmtime(p) for p in paths)


def build_wheel(wheel_dir: str) -> str:
    """`pip wheel .` into wheel_dir, unless a wheel there is newer than every native source."""
    os.makedirs(wheel_dir, exist_ok=True)
    existing = sorted(glob.glob(os.path.join(wheel_dir, "dancelm_native-*.whl")), key=os.path.getmtime)
    if existing and os.path.getmtime(existing[-1]) > newest_source_mtime():
        return existing[-1]
    print("package_addon.py: building the native wheel (pip wheel .)", file=sys.stderr)
    done = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", wheel_dir, REPO])
    if done.returncode != 0:
        fail("pip wheel . failed")
    existing = sorted(glob.glob(os.path.join(wheel_dir, "dancelm_native-*.whl")), key=os.path.getmtime)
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
                    text = manifest_with_wheels(fh.read(), [os.path.basename(wheel)] if wheel else [])
                entries.append((arc, text.encode("utf-8")))
            else:
                entries.append((arc, path))
    entries.append((f"dancelm/native/{os.path.basename(library)}", library))
    if wheel:
        entries.append((f"dancelm/wheels/{os.path.basename(wheel)}", wheel))
    if model:
        entries.append(("dancelm/models/demo.safetensors", model))

    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    partial = out + ".part"
    with zipfile.ZipFile(partial, "w", compression=zipfile.ZIP_DEFLATED) as z:
        for arc, src in entries:
            if isinstance(src, bytes):
                z.writestr(arc, src)
            else:
                z.write(src, arc)
    os.replace(partial, out)
    return [arc for arc, _ in entries]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", required=True, help="zip file to write")
    p.add_argument("--build-dir", default=os.environ.get("DANCELM_BUILD_DIR", os.path.join(REPO, "build")),
                   help="CMake build folder holding dancelm_native*.so (default: $DANCELM_BUILD_DIR or build/)")
    m = p.add_mutually_exclusive_group()
    m.add_argument("--model", help=f"model file to bundle (default: {os.path.relpath(DEFAULT_MODEL, REPO)})")
    m.add_argument("--no-model", action="store_true", help="bundle no model")
    w = p.add_mutually_exclusive_group()
    w.add_argument("--wheel", help="a built dancelm_native wheel to bundle")
    w.add_argument("--build-wheel", action="store_true",
                   help="build the wheel with `pip wheel .` (into dist/wheels, reused while up to date)")
    w.add_argument("--no-wheel", action="store_true", help="no wheel (legacy install only; the default)")
    args = p.parse_args(argv)

    model = None
    if args.model:
        if not os.path.isfile(args.model):
            fail(f"--model: no such file '{args.model}'")
        model = args.model
    elif not args.no_model:
        if not os.path.isfile(DEFAULT_MODEL):
            fail(f"the demo model {DEFAULT_MODEL} is missing (train it, pass --model FILE, or --no-model)")
        model = DEFAULT_MODEL
    wheel = None
    if args.wheel:
        if not os.path.isfile(args.wheel) or not args.wheel.endswith(".whl"):
            fail(f"--wheel: '{args.wheel}' is not a wheel file")
        if os.path.getmtime(args.wheel) < newest_source_mtime():
            # An extension loads the wheel's module: one older than the sources may not match
            # the add-on's Python (new bindings), so it is refused rather than shipped.
            fail(f"--wheel: '{args.wheel}' is older than the native sources; rebuild it (--build-wheel)")
        wheel = args.wheel
    elif args.build_wheel:
        wheel = build_wheel(os.path.join(REPO, "dist", "wheels"))
    names = package(args.out, args.build_dir, model, wheel)
    size = os.path.getsize(args.out) / 1e6
    print(f"package_addon.py: wrote {args.out} ({len(names)} files, {size:.1f} MB; model: "
          f"{'yes' if model else 'no'}, wheel: {os.path.basename(wheel) if wheel else 'no'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
