#!/usr/bin/env bash
# The main job on a fresh Debian 12 machine: installs and builds what is missing, then
# tokenizes a real dance take (CMU salsa 60_01) and prints its text form and the
# quantization report of the default tokenizer.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/setup_env.sh"

DATA="${DANCELM_SHARED_DATA:-$DANCELM_ROOT/../shared/data}"
TAKE="$DATA/cmu/60_01_scaled.bvh"
if [ ! -f "$TAKE" ]; then
  echo "demo: the real take $TAKE is missing (set DANCELM_SHARED_DATA to the data folder)" >&2
  exit 2
fi
OUT="${DANCELM_DEMO_OUT:-$DANCELM_ROOT/out/demo}"
mkdir -p "$OUT"

echo "== Text form of $TAKE at 30 fps (first 3 frames; the whole take is in $OUT/60_01.txt)"
"$DANCELM_BUILD_DIR/dancelm" tokenize "$TAKE" --text > "$OUT/60_01.txt"
cut -d' ' -f1-8 "$OUT/60_01.txt"
echo
echo "== Quantization report (256 bins, ranges fitted on this take)"
"$DANCELM_BUILD_DIR/dancelm" tokenize "$TAKE" --json > "$OUT/60_01_report.json"
python3 - "$OUT/60_01_report.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
print(f"frames {r['frames']}, tokens {r['tokens']}, mean abs error {r['mean_abs_error_deg']:.3f} deg, "
      f"max {r['max_abs_error_deg']:.3f} deg (in range {r['max_abs_in_range_error_deg']:.3f} deg)")
print(f"{'joint':16s} {'mean deg':>9s} {'max deg':>9s} {'half bin':>9s}")
for joint, e in r["per_joint"].items():
    print(f"{joint:16s} {e['mean_abs_error_deg']:9.3f} {e['max_abs_error_deg']:9.3f} {e['half_bin_deg']:9.3f}")
PY
echo
echo "demo: wrote $OUT/60_01.txt and $OUT/60_01_report.json"
