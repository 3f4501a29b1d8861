#!/usr/bin/env bash
# Checks the code style: Python with ruff (lint and format, configured in pyproject.toml) and
# C++ with clang-format (.clang-format), both at 100 columns. scripts/test.sh runs it;
# `scripts/check_style.sh --fix` formats the code and applies ruff's safe fixes instead.
# The tools are the pinned ones of requirements.txt, in .venv (scripts/setup_env.sh).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
BIN="$ROOT/.venv/bin"
mapfile -t cxx < <(git ls-files '*.cpp' '*.h')

if [ "${1:-}" = "--fix" ]; then
  "$BIN/ruff" check --fix .
  "$BIN/ruff" format .
  "$BIN/clang-format" -i "${cxx[@]}"
  exit 0
fi

status=0
"$BIN/ruff" check . || status=1
"$BIN/ruff" format --check . || status=1
"$BIN/clang-format" --dry-run --Werror "${cxx[@]}" || status=1
[ $status -eq 0 ] && echo "style: ruff check, ruff format and clang-format clean (${#cxx[@]} C++ files)"
exit $status
