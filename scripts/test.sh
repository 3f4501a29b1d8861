#!/usr/bin/env bash
# Installs, builds and runs every test suite: GoogleTest (ctest), pytest on the native
# module and the Python tools, and the Blender tests (headless Blender 3.4 and bpy 5.x).
# Every suite runs even when an earlier one fails; the exit code is non-zero if any failed.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup_env.sh"

status=0
run_suite() {  # run_suite NAME COMMAND...
  echo
  echo "=== $1"
  shift
  "$@" || status=1
}

run_suite "native (ctest)" ctest --test-dir "$DANCELM_BUILD_DIR" --output-on-failure -j2
run_suite "python (pytest)" "$DANCELM_ROOT/.venv/bin/python" -m pytest -q "$DANCELM_ROOT/tests/python"
# The Blender 4.2+ extension test installs the add-on with the native module's wheel:
# build it with `pip wheel .` (reused while newer than the native sources).
run_suite "native wheel (pip wheel .)" "$DANCELM_ROOT/.venv/bin/python" "$DANCELM_ROOT/scripts/package_addon.py" \
  --build-wheel --no-model --build-dir "$DANCELM_BUILD_DIR" --out "$DANCELM_BUILD_DIR/dancelm-addon-wheel.zip"
if [ -d "$DANCELM_ROOT/tests/blender" ] && ls "$DANCELM_ROOT"/tests/blender/test_*.py >/dev/null 2>&1; then
  run_suite "blender (pytest, Blender 3.4 and bpy)" "$DANCELM_ROOT/.venv/bin/python" -m pytest -q "$DANCELM_ROOT/tests/blender"
fi
exit $status
