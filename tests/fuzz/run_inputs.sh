#!/usr/bin/env bash
# run_inputs.sh HARNESS DIR...: runs a libFuzzer harness once on every file in the given
# folders (its committed seeds and the regression inputs of crashes it once found), as a
# test: ctest in a fuzz build calls it per harness. Missing or empty folders are fine.
set -euo pipefail
harness="$1"
shift
inputs=()
for dir in "$@"; do
  [ -d "$dir" ] || continue
  while IFS= read -r -d '' f; do inputs+=("$f"); done < <(find "$dir" -type f ! -name '*.md' -print0 | sort -z)
done
if [ ${#inputs[@]} -eq 0 ]; then
  echo "no inputs for $harness in: $*"
  exit 0
fi
echo "running $harness on ${#inputs[@]} inputs"
exec "$harness" "${inputs[@]}"
