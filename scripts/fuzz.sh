#!/usr/bin/env bash
# scripts/fuzz.sh [--seconds N] [--only HARNESS]... [--build-tests] [--no-run]
#
# Builds the libFuzzer harnesses of tests/fuzz with ASan and UBSan (clang, in build-fuzz/;
# DANCELM_FUZZ_BUILD_DIR overrides it), makes their seed corpora from real files
# (tests/fuzz/make_seeds.py), and runs each harness for N seconds (default 60), one after
# the other. For each harness it prints executions, coverage, and the crashes, leaks,
# timeouts, out-of-memory stops and UB reports found, and writes them all to
# build-fuzz/fuzz/summary.json. Exit code 1 if any harness found anything.
#
# A harness stops at its first finding (libFuzzer's default). The input is saved under
# build-fuzz/fuzz/artifacts/<harness>/ and copied to tests/fixtures/fuzz/<harness>/, where
# ctest in the fuzz build runs it again (tests/fuzz/run_inputs.sh): commit it with the fix
# and a test that names the expected error.
#
#   --only HARNESS   run only this harness (fuzz_bvh, fuzz_generate, fuzz_mapping,
#                    fuzz_model_file, fuzz_text, fuzz_wav); repeatable
#   --build-tests    also build the GoogleTest suite in the same sanitizer build (test.sh)
#   --no-run         build and make seeds, run nothing
#
# The working corpus of each harness is kept in build-fuzz/fuzz/corpus/<harness>/, so
# successive runs continue where the last one stopped.
set -euo pipefail

seconds=60
only=()
build_tests=0
run=1
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds="$2"; shift 2 ;;
    --only) only+=("$2"); shift 2 ;;
    --build-tests) build_tests=1; shift ;;
    --no-run) run=0; shift ;;
    -h|--help) sed -n '2,22p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "fuzz.sh: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
done
case "$seconds" in ''|*[!0-9]*) echo "fuzz.sh: --seconds needs a whole number, got '$seconds'" >&2; exit 2 ;; esac

# The normal build (the native module makes the seeds) and the Python environment.
source "$(dirname "${BASH_SOURCE[0]}")/setup_env.sh"
log() { printf '[fuzz] %s\n' "$*" >&2; }

FUZZ_BUILD="${DANCELM_FUZZ_BUILD_DIR:-$DANCELM_ROOT/build-fuzz}"
WORK="$FUZZ_BUILD/fuzz"
FUZZ_SRC="$DANCELM_ROOT/tests/fuzz"
REGRESSIONS="$DANCELM_ROOT/tests/fixtures/fuzz"

# Harnesses: one per tests/fuzz/fuzz_*.cpp. Per harness: the longest input libFuzzer makes
# (the BVH and text seeds are at most ~14 KB; the model seeds include frame-tiny in float32,
# about 0.7 MB, which must not be cut; the WAV seeds at most 16 KB) and its dictionary
# tests/fuzz/<harness>.dict where it has one.
harnesses=()
for src in "$FUZZ_SRC"/fuzz_*.cpp; do harnesses+=("$(basename "$src" .cpp)"); done
[ ${#only[@]} -gt 0 ] && harnesses=("${only[@]}")
max_len_of() {
  case "$1" in
    fuzz_text) echo 4096 ;;
    fuzz_bvh) echo 16384 ;;
    fuzz_mapping) echo 4096 ;;
    fuzz_wav) echo 16384 ;;
    fuzz_model_file) echo 1048576 ;;
    fuzz_generate) echo 512 ;;
    *) echo 32768 ;;
  esac
}

# --- build -----------------------------------------------------------------------------
# DANCELM_WERROR: clang's warnings fail this build as g++'s fail scripts/setup_env.sh's.
if [ ! -f "$FUZZ_BUILD/build.ninja" ] ||
   ! grep -q '^DANCELM_WERROR:BOOL=ON' "$FUZZ_BUILD/CMakeCache.txt"; then
  log "configuring $FUZZ_BUILD (clang, ASan + UBSan, libFuzzer)"
  cmake -S "$DANCELM_ROOT" -B "$FUZZ_BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Debug -DDANCELM_WERROR=ON \
    -DCMAKE_CXX_COMPILER=clang++ -DDANCELM_BUILD_FUZZERS=ON -DDANCELM_BUILD_CLI=OFF \
    -DPython_EXECUTABLE="$DANCELM_ROOT/.venv/bin/python" \
    -Dpybind11_DIR="$("$DANCELM_ROOT/.venv/bin/python" -m pybind11 --cmakedir)" >/dev/null
fi
targets=("${harnesses[@]}")
[ "$build_tests" = 1 ] && targets+=(dancelm_tests)
log "building ${targets[*]}"
if ! cmake --build "$FUZZ_BUILD" -j"$(nproc)" --target "${targets[@]}" > "$FUZZ_BUILD/last_build.log" 2>&1; then
  cat "$FUZZ_BUILD/last_build.log" >&2
  log "build failed (log: $FUZZ_BUILD/last_build.log)"
  exit 1
fi

# --- seeds -----------------------------------------------------------------------------
rm -rf "$WORK/seeds"
"$DANCELM_ROOT/.venv/bin/python" "$FUZZ_SRC/make_seeds.py" --out "$WORK/seeds" >&2
[ "$run" = 1 ] || exit 0

# --- run -------------------------------------------------------------------------------
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=0}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
status=0
summary=()
log "load average before: $(cut -d' ' -f1-3 /proc/loadavg), $(nproc) cores"
for h in "${harnesses[@]}"; do
  corpus="$WORK/corpus/$h"
  artifacts="$WORK/artifacts/$h"
  logfile="$WORK/$h.log"
  mkdir -p "$corpus" "$artifacts"
  find "$artifacts" -type f -delete
  inputs=("$corpus" "$WORK/seeds/$h")
  for extra in "$FUZZ_SRC/seeds/$h" "$REGRESSIONS/$h"; do [ -d "$extra" ] && inputs+=("$extra"); done
  # A harness whose input is a byte code rather than text (fuzz_mapping's word indices) has
  # no dictionary: libFuzzer refuses to start on a -dict file that does not exist.
  dict=()
  [ -f "$FUZZ_SRC/$h.dict" ] && dict=(-dict="$FUZZ_SRC/$h.dict")
  log "$h: ${seconds} s (log: $logfile)"
  rc=0
  "$FUZZ_BUILD/tests/fuzz/$h" -max_total_time="$seconds" -print_final_stats=1 \
    "${dict[@]}" -max_len="$(max_len_of "$h")" -timeout=10 -rss_limit_mb=2048 \
    -artifact_prefix="$artifacts/" "${inputs[@]}" > "$logfile" 2>&1 || rc=$?

  stat() { sed -n "s/^stat::$1: *//p" "$logfile" | tail -1; }
  execs="$(stat number_of_executed_units)"; execs="${execs:-0}"
  rate="$(stat average_exec_per_sec)"; rate="${rate:-0}"
  rss="$(stat peak_rss_mb)"; rss="${rss:-0}"
  last="$(grep -E '^#[0-9]+' "$logfile" | tail -1 || true)"
  cov="$(sed -n 's/.* cov: \([0-9]*\).*/\1/p' <<<"$last")"; cov="${cov:-0}"
  ft="$(sed -n 's/.* ft: \([0-9]*\).*/\1/p' <<<"$last")"; ft="${ft:-0}"
  corp="$(sed -n 's/.* corp: \([0-9]*\).*/\1/p' <<<"$last")"; corp="${corp:-0}"
  edges="$(sed -n 's/^INFO: Loaded [0-9]* modules *(\([0-9]*\) inline 8-bit counters).*/\1/p' "$logfile" | head -1)"
  edges="${edges:-0}"
  count() { find "$artifacts" -type f -name "$1-*" | wc -l; }
  crashes="$(count crash)"; leaks="$(count leak)"; timeouts="$(count timeout)"; ooms="$(count oom)"
  ub="$(grep -c 'runtime error:' "$logfile" || true)"
  found=$((crashes + leaks + timeouts + ooms + ub))
  if [ "$found" -gt 0 ] || { [ "$rc" -ne 0 ] && [ "$execs" = 0 ]; }; then status=1; fi
  if [ "$rc" -ne 0 ] && [ "$found" -eq 0 ]; then
    log "$h exited with code $rc without a saved input: see $logfile"
    status=1
  fi
  for a in "$artifacts"/*; do
    [ -f "$a" ] || continue
    mkdir -p "$REGRESSIONS/$h"
    cp "$a" "$REGRESSIONS/$h/"
    log "$h: new regression input tests/fixtures/fuzz/$h/$(basename "$a") (fix it, add a test, commit both)"
  done
  summary+=("$(printf '{"harness": "%s", "seconds": %s, "executions": %s, "exec_per_s": %s, "coverage_edges": %s, "edges_instrumented": %s, "features": %s, "corpus": %s, "crashes": %s, "leaks": %s, "timeouts": %s, "ooms": %s, "ub_reports": %s, "peak_rss_mb": %s}' \
    "$h" "$seconds" "$execs" "$rate" "$cov" "$edges" "$ft" "$corp" "$crashes" "$leaks" "$timeouts" "$ooms" "$ub" "$rss")")
done
load_after="$(cut -d' ' -f1-3 /proc/loadavg)"
log "load average after: $load_after"

# --- report ----------------------------------------------------------------------------
printf '%s\n' "${summary[@]}" | "$DANCELM_ROOT/.venv/bin/python" -c '
import json, sys
rows = [json.loads(line) for line in sys.stdin if line.strip()]
out = {"load_average_after": sys.argv[2], "harnesses": rows}
with open(sys.argv[1], "w") as f:
    json.dump(out, f, indent=1)
head = ("harness", "seconds", "executions", "exec/s", "coverage (edges)", "features", "corpus",
        "crashes", "leaks", "timeouts", "ooms", "UB reports")
table = [head] + [(r["harness"], str(r["seconds"]), "{:,}".format(r["executions"]), str(r["exec_per_s"]),
                   "{:,} of {:,}".format(r["coverage_edges"], r["edges_instrumented"]),
                   "{:,}".format(r["features"]), str(r["corpus"]), str(r["crashes"]), str(r["leaks"]),
                   str(r["timeouts"]), str(r["ooms"]), str(r["ub_reports"])) for r in rows]
widths = [max(len(row[i]) for row in table) for i in range(len(head))]
for row in table:
    print("  ".join(cell.ljust(w) for cell, w in zip(row, widths)).rstrip())
' "$WORK/summary.json" "$load_after"
[ "$status" = 0 ] && log "no crashes, leaks, timeouts, ooms or UB reports" || log "findings above (inputs in $WORK/artifacts)"
exit $status
