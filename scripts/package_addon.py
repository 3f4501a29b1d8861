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
import os
import sys

from dancelm_tools import REPO, build_dir
from dancelm_tools.addon_package import (
    DEFAULT_MODEL,
    build_wheel,
    fail,
    newest_source_mtime,
    package,
)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", required=True, help="zip file to write")
    p.add_argument(
        "--build-dir",
        default=build_dir(),
        help=(
            "CMake build folder holding dancelm_native*.so (default: $DANCELM_BUILD_DIR or build/)"
        ),
    )
    m = p.add_mutually_exclusive_group()
    m.add_argument(
        "--model", help=f"model file to bundle (default: {os.path.relpath(DEFAULT_MODEL, REPO)})"
    )
    m.add_argument("--no-model", action="store_true", help="bundle no model")
    w = p.add_mutually_exclusive_group()
    w.add_argument("--wheel", help="a built dancelm_native wheel to bundle")
    w.add_argument(
        "--build-wheel",
        action="store_true",
        help="build the wheel with `pip wheel .` (into dist/wheels, reused while up to date)",
    )
    w.add_argument(
        "--no-wheel", action="store_true", help="no wheel (legacy install only; the default)"
    )
    args = p.parse_args(argv)

    model = None
    if args.model:
        if not os.path.isfile(args.model):
            fail(f"--model: no such file '{args.model}'")
        model = args.model
    elif not args.no_model:
        if not os.path.isfile(DEFAULT_MODEL):
            fail(
                f"the demo model {DEFAULT_MODEL} is missing "
                "(train it, pass --model FILE, or --no-model)"
            )
        model = DEFAULT_MODEL
    wheel = None
    if args.wheel:
        if not os.path.isfile(args.wheel) or not args.wheel.endswith(".whl"):
            fail(f"--wheel: '{args.wheel}' is not a wheel file")
        if os.path.getmtime(args.wheel) < newest_source_mtime():
            # An extension loads the wheel's module: one older than the sources may not match
            # the add-on's Python (new bindings), so it is refused rather than shipped.
            fail(
                f"--wheel: '{args.wheel}' is older than the native sources; "
                "rebuild it (--build-wheel)"
            )
        wheel = args.wheel
    elif args.build_wheel:
        wheel = build_wheel(os.path.join(REPO, "dist", "wheels"))
    names = package(args.out, args.build_dir, model, wheel)
    size = os.path.getsize(args.out) / 1e6
    print(
        f"package_addon.py: wrote {args.out} ({len(names)} files, {size:.1f} MB; model: "
        f"{'yes' if model else 'no'}, wheel: {os.path.basename(wheel) if wheel else 'no'})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
