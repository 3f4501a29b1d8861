#!/usr/bin/env bash
# Installs what dancelm needs on a fresh Debian 12 machine and builds the native code.
# Sourced by scripts/demo.sh and scripts/test.sh. Idempotent: every step checks first, so a
# second run only rebuilds what changed (a few seconds).
set -euo pipefail

DANCELM_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export DANCELM_ROOT
cd "$DANCELM_ROOT"

log() { printf '[setup] %s\n' "$*" >&2; }

# --- Debian packages -------------------------------------------------------------------
# blender: Debian's Blender 3.4.1 for the headless add-on tests; python3-numpy: numpy for
# Debian's own Python, which that Blender uses (blender does not pull it in). clang,
# libclang-rt-14-dev (libFuzzer, ASan, UBSan) and libomp-14-dev (OpenMP for clang): the
# sanitizer and fuzz build (scripts/fuzz.sh).
# nodejs: runs the Flamenco job type's compiler in tests/python/tools/test_batch_cli.py.
APT_PACKAGES=(g++ ccache libeigen3-dev libgtest-dev nlohmann-json3-dev blender python3-numpy xvfb ffmpeg
              clang libclang-rt-14-dev libomp-14-dev nodejs)
missing=()
for pkg in "${APT_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed" || missing+=("$pkg")
done
if [ ${#missing[@]} -gt 0 ]; then
  log "installing Debian packages: ${missing[*]}"
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# --- Python environments ---------------------------------------------------------------
# .venv: tests, training, tools (requirements.txt). .venv-bpy: Blender as a Python module,
# which needs numpy < 2 (requirements-bpy.txt). Each is reinstalled only when its
# requirements file changes.
PYTHON="${PYTHON:-python3}"
ensure_venv() {  # ensure_venv DIR REQUIREMENTS
  local dir="$1" req="$2" stamp="$1/.requirements.sha256"
  local want
  want="$(sha256sum "$req" | cut -d' ' -f1)"
  if [ ! -x "$dir/bin/python" ]; then
    log "creating $dir"
    "$PYTHON" -m venv "$dir"
  fi
  if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
    log "installing $req into $dir"
    "$dir/bin/pip" install -q --disable-pip-version-check -r "$req"
    echo "$want" > "$stamp"
  fi
}
ensure_venv .venv requirements.txt
if [ "${DANCELM_SKIP_BPY:-0}" != "1" ]; then
  ensure_venv .venv-bpy requirements-bpy.txt
fi
export PATH="$DANCELM_ROOT/.venv/bin:$PATH"

# --- This checkout's Python packages ---------------------------------------------------
# dancelm_tools (scripts/pyproject.toml) and the add-on's package dancelm (addon/
# pyproject.toml; in plain Python only its bpy-free core loads), installed into .venv in
# editable mode: `import dancelm_tools` finds this checkout's files from any folder. Several
# checkouts may share one .venv (git worktrees), whose editable install points at one of
# them: a checkout that is not the installed one puts its own folder first on PYTHONPATH.
own_python_paths=()
ensure_editable() {  # ensure_editable PROJECT_DIR PACKAGE
  local project="$DANCELM_ROOT/$1" installed
  installed="$(cd / && env -u PYTHONPATH "$DANCELM_ROOT/.venv/bin/python" -c \
    "import importlib.util as u, os; s = u.find_spec('$2'); print(os.path.dirname(os.path.dirname(s.origin)) if s else '')")"
  if [ -z "$installed" ] || [ ! -d "$installed" ]; then
    log "installing $1 into .venv (editable)"
    "$DANCELM_ROOT/.venv/bin/pip" install -q --disable-pip-version-check --no-deps \
      --no-build-isolation -e "$project"
    installed="$project"
  fi
  [ "$(realpath "$installed")" = "$(realpath "$project")" ] || own_python_paths+=("$project")
}
ensure_editable scripts dancelm_tools
ensure_editable addon dancelm

# --- Native build ----------------------------------------------------------------------
# ccache: the native wheel (`pip wheel .`, which scripts/test.sh builds for the extension
# test) compiles the same sources with the same flags as build/ and takes these objects from
# the cache instead of compiling them a second time. A launcher the caller chose is kept.
if [ -z "${CMAKE_CXX_COMPILER_LAUNCHER:-}" ] && command -v ccache >/dev/null; then
  export CMAKE_CXX_COMPILER_LAUNCHER=ccache
fi
BUILD_DIR="${DANCELM_BUILD_DIR:-$DANCELM_ROOT/build}"
export DANCELM_BUILD_DIR="$BUILD_DIR"
# DANCELM_WERROR: warnings fail the build (a build folder configured before it is
# configured again).
if [ ! -f "$BUILD_DIR/build.ninja" ] ||
   ! grep -q '^DANCELM_WERROR:BOOL=ON' "$BUILD_DIR/CMakeCache.txt"; then
  log "configuring $BUILD_DIR"
  cmake -S "$DANCELM_ROOT" -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release -DDANCELM_WERROR=ON \
    -DPython_EXECUTABLE="$DANCELM_ROOT/.venv/bin/python" \
    -Dpybind11_DIR="$("$DANCELM_ROOT/.venv/bin/python" -m pybind11 --cmakedir)" >/dev/null
fi
log "building native code"
if ! cmake --build "$BUILD_DIR" -j"$(nproc)" > "$BUILD_DIR/last_build.log" 2>&1; then
  cat "$BUILD_DIR/last_build.log" >&2
  log "build failed (log: $BUILD_DIR/last_build.log)"
  exit 1
fi
grep -iE 'warning' "$BUILD_DIR/last_build.log" >&2 || true
# The native module of this build, and this checkout's own packages where .venv's editable
# install is another checkout's.
python_path="$BUILD_DIR"
for p in "${own_python_paths[@]}"; do python_path="$python_path:$p"; done
export PYTHONPATH="$python_path${PYTHONPATH:+:$PYTHONPATH}"
