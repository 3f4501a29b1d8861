#!/usr/bin/env bash
# Installs, builds and runs every test suite: the code style (scripts/check_style.sh: ruff,
# clang-format, 100 columns), GoogleTest (ctest), pytest on the native
# module and the Python tools, the Blender tests (headless Blender 3.4 and bpy 5.x), and
# under ASan and UBSan (clang, build-fuzz/): each libFuzzer harness for a short run and the
# GoogleTest suite with the harnesses' regression inputs.
# setup_env.sh builds with DANCELM_WERROR=ON, so a compiler warning fails the build.
# Every suite runs even when an earlier one fails; the exit code is non-zero if any failed.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup_env.sh"

# librosa's numba functions compile on its first import (minutes on a fresh .venv, in
# tests/python/native/test_beats_librosa.py): compile them into numba's cache on the core that the
# style check, ctest's longest test and the mostly single-threaded pytest leave idle, so that
# the test loads them. The same compilation either way; the test asserts what it asserted.
# Two processes compiling into numba's cache at once crashed one (a segmentation fault): the
# warm-up holds a lock file, the test runs last (its marker) and waits for the lock first.
export DANCELM_LIBROSA_WARMUP_LOCK="$DANCELM_BUILD_DIR/librosa_warmup.lock"
flock "$DANCELM_LIBROSA_WARMUP_LOCK" "$DANCELM_ROOT/.venv/bin/python" -c "import librosa.beat" \
  > "$DANCELM_BUILD_DIR/librosa_warmup.log" 2>&1 &
librosa_warmup=$!

status=0
run_suite() {  # run_suite NAME COMMAND...
  echo
  echo "=== $1"
  shift
  "$@" || status=1
}

run_suite "style (ruff, clang-format)" "$DANCELM_ROOT/scripts/check_style.sh"
run_suite "native (ctest)" ctest --test-dir "$DANCELM_BUILD_DIR" --output-on-failure -j2
run_suite "python (pytest)" "$DANCELM_ROOT/.venv/bin/python" -m pytest -q "$DANCELM_ROOT/tests/python"
# The Blender 4.2+ extension test installs the add-on with the native module's wheel:
# build it with `pip wheel .` (reused while newer than the native sources), with build/'s
# compiler and -Werror, so that its compiler commands for the core are build/'s and ccache
# serves them (setup_env.sh); otherwise CMake there picks g++ by another name, a cache miss.
build_cxx="$(sed -n 's/^CMAKE_CXX_COMPILER:[A-Z]*=//p' "$DANCELM_BUILD_DIR/CMakeCache.txt")"
run_suite "native wheel (pip wheel .)" \
  env CMAKE_ARGS="-DDANCELM_WERROR=ON${build_cxx:+ -DCMAKE_CXX_COMPILER=$build_cxx}" \
  "$DANCELM_ROOT/.venv/bin/python" "$DANCELM_ROOT/scripts/package_addon.py" \
  --build-wheel --no-model --build-dir "$DANCELM_BUILD_DIR" --out "$DANCELM_BUILD_DIR/dancelm-addon-wheel.zip"
if [ -d "$DANCELM_ROOT/tests/blender" ] && ls "$DANCELM_ROOT"/tests/blender/test_*.py >/dev/null 2>&1; then
  run_suite "blender (pytest, Blender 3.4 and bpy)" "$DANCELM_ROOT/.venv/bin/python" -m pytest -q "$DANCELM_ROOT/tests/blender"
fi
# Sanitizers (scripts/fuzz.sh builds build-fuzz/): each parser harness for
# DANCELM_CI_FUZZ_SECONDS (default 10: a smoke run over the seeds and the regression inputs;
# scripts/fuzz.sh --seconds 300 and more is the real search), then the native suite once
# under ASan and UBSan. Together about four minutes on a fresh 2-core machine, most of it
# the sanitizer build (docs/RELIABILITY.md, "The native readers").
fuzz_seconds="${DANCELM_CI_FUZZ_SECONDS:-10}"
run_suite "fuzz (libFuzzer, ASan+UBSan, ${fuzz_seconds} s per harness)" \
  "$DANCELM_ROOT/scripts/fuzz.sh" --seconds "$fuzz_seconds" --build-tests
run_suite "native under ASan+UBSan (ctest, build-fuzz)" \
  ctest --test-dir "${DANCELM_FUZZ_BUILD_DIR:-$DANCELM_ROOT/build-fuzz}" --output-on-failure -j2
wait "$librosa_warmup" || true
exit $status
