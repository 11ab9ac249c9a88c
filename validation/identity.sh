#!/usr/bin/env bash
# Writes the outputs that a refactoring must leave byte-identical into DIR, so that two builds
# can be compared with `diff -r DIR_BEFORE DIR_AFTER`:
#   - engine state fingerprints of `granflow dem bench` (chute-hertz, chute-hooke, shear-cell;
#     1500 steps; 1 and 2 threads),
#   - plane-shear case C (Table 3.2) and the quasi-static case: summary.json (wall time removed),
#     timeseries.csv, profiles.csv,
#   - framework.csv of the README's first command,
#   - the three thesis inclined-flow profiles (Tables 6.4-6.6).
# Usage: validation/identity.sh GRANFLOW_BINARY CHUTE_DATA_FILE DIR [--quick]
# (--quick skips the two plane-shear runs, about 3 minutes on one core).
set -euo pipefail
G=$1; D=$2; OUT=$3; QUICK=${4:-}
mkdir -p "$OUT"
for p in chute-hertz chute-hooke shear-cell; do
  for t in 1 2; do
    extra=(); [ "$p" != shear-cell ] && extra=(--data "$D")
    "$G" dem bench "$p" "${extra[@]}" --steps 1500 --threads "$t" \
      | python3 -c 'import json,sys; print(json.load(sys.stdin)["state_fingerprint"])' > "$OUT/fp-$p-$t.txt"
  done
done
rm -rf "$OUT/framework"
"$G" framework --model stress-coefficient,savage1982,louge2003 --preset table-6.3 \
  --void-ratio 0.60:1.30:0.01 --shear-velocity 0.0247,0.247,0.443,1,2.5,5,10 --out "$OUT/framework" >/dev/null
find "$OUT/framework" -type f ! -name framework.csv -delete
for c in 6.4 6.5 6.6; do
  rm -rf "$OUT/incline-$c"
  "$G" incline "examples/incline/table-$c.toml" --out "$OUT/incline-$c" >/dev/null
  find "$OUT/incline-$c" -type f ! -name profile.csv -delete
done
if [ "$QUICK" != --quick ]; then
  for c in table-3.2-C quasi-static; do
    rm -rf "$OUT/ps-$c"
    "$G" dem plane-shear "examples/dem/$c.toml" --out "$OUT/ps-$c" >/dev/null 2>&1
    python3 - "$OUT/ps-$c/summary.json" <<'PY'
import json, sys
p = sys.argv[1]; s = json.load(open(p))
for k in [k for k in s if "wall" in k]: del s[k]
json.dump(s, open(p, "w"), indent=1, sort_keys=True)
PY
    find "$OUT/ps-$c" -type f ! -name summary.json ! -name timeseries.csv ! -name profiles.csv -delete
  done
fi
echo "identity outputs in $OUT"
