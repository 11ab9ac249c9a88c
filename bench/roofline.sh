#!/usr/bin/env bash
# The roofline of docs/dem.md ("Roofline"): builds granflow with the per-pass clocks
# (`--features pass-timing`, in target/passes so the normal build is untouched), measures this
# machine's ceilings (`granflow dem bench machine`), runs the chute problems REPS times each,
# alternating, one thread, keeps the fastest run of each, and writes the table and the figure.
#
#     DATA=path/to/data.chute.gz bench/roofline.sh          # REPS=3 STEPS=1000 OUT=out/roofline
#
# The figure needs matplotlib (`pip install matplotlib`); PYTHON picks the interpreter.
set -euo pipefail
cd "$(dirname "$0")/.."
: "${DATA:?DATA must name the LAMMPS bench data.chute (gzip accepted)}"
REPS=${REPS:-3}
STEPS=${STEPS:-1000}
OUT=${OUT:-out/roofline}
PYTHON=${PYTHON:-python3}
FIG=${FIG:-$OUT/roofline}
cargo build --release -p granflow-cli --features pass-timing --target-dir target/passes
GF=target/passes/release/granflow
mkdir -p "$OUT"
$GF dem bench machine > "$OUT/machine.json"
for r in $(seq 1 "$REPS"); do
  for p in chute-hertz chute-hooke; do
    $GF dem bench $p --data "$DATA" --steps "$STEPS" > "$OUT/$p.$r.json"
  done
done
best=()
for p in chute-hertz chute-hooke; do
  best+=("$("$PYTHON" - "$OUT" "$p" "$REPS" <<'PY'
import json, sys
out, p, reps = sys.argv[1], sys.argv[2], int(sys.argv[3])
runs = [f"{out}/{p}.{r}.json" for r in range(1, reps + 1)]
print(min(runs, key=lambda f: json.load(open(f))["wall_seconds"]))
PY
)")
done
echo "fastest runs: ${best[*]}"
"$PYTHON" bench/roofline.py --machine "$OUT/machine.json" --out "$FIG" "${best[@]}"
