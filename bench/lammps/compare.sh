#!/usr/bin/env bash
# Side-by-side throughput of granflow and LAMMPS on the chute benchmark, in one run on this
# machine: LAMMPS bench/in.chute (gran/hooke/history) and in.chute-hertz (pair granular,
# Hertz-Mindlin, SI-scaled state) against `granflow dem bench chute-hooke` / `chute-hertz`, with
# 1 and 2 workers (LAMMPS: MPI ranks; granflow: threads). Runs alternate between the codes and
# repeat REPS times; the table gives the fastest run and the spread (slowest/fastest).
#
# Usage: DATA=path/to/data.chute.gz bench/lammps/compare.sh   (env: REPS=3 STEPS=1000; DATA is
#        LAMMPS's bench/data.chute (gzipped or not), with LAMMPS's bench/in.chute beside it;
#        neither is shipped with granflow; GF=path/to/granflow runs that binary instead of
#        building this checkout's)
# The Hertz rows compare different dashpots (granflow: PFC form of thesis Eq. 3.3; LAMMPS:
# damping tsuji): see docs/dem.md, "Performance".
# Needs: lmp (Debian package lammps), mpirun (for 2 ranks), python3, cargo.
set -euo pipefail
cd "$(dirname "$0")/../.."
REPS=${REPS:-3}
STEPS=${STEPS:-1000}
DATA=${DATA:-}
[ -f "$DATA" ] || { echo "data file $DATA not found (set DATA=)" >&2; exit 1; }
command -v lmp >/dev/null || { echo "lmp not found: apt-get install -y lammps" >&2; exit 1; }
if [ -z "${GF:-}" ]; then
  cargo build --release --quiet -p granflow-cli
  GF=$PWD/target/release/granflow
fi
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
zcat -f "$DATA" > "$WORK/data.chute"
python3 bench/lammps/scale_chute.py "$WORK/data.chute" "$WORK/data.chute.si"
sed "s/^run.*/run $STEPS/" "$(dirname "$DATA")/in.chute" > "$WORK/in.chute"
cp bench/lammps/in.chute-hertz "$WORK/"
# The Hertz time step granflow uses (0.25 x Rayleigh), passed to LAMMPS.
DT=$("$GF" dem bench chute-hertz --data "$WORK/data.chute" --steps 1 | python3 -c 'import json,sys; print(repr(json.load(sys.stdin)["time_step"]))')
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1

lammps() { # input workers -> loop seconds
  local cmd=(lmp -in "$1" -log none -var dt "$DT" -var nsteps "$STEPS")
  if [ "$2" -gt 1 ]; then cmd=(mpirun -np "$2" --oversubscribe "${cmd[@]}"); fi
  (cd "$WORK" && "${cmd[@]}" 2>&1) | awk '/^Loop time of/{print $4}'
}
granflow() { # problem threads -> wall seconds
  "$GF" dem bench "$1" --data "$WORK/data.chute" --steps "$STEPS" --threads "$2" \
    | python3 -c 'import json,sys; print(json.load(sys.stdin)["wall_seconds"])'
}

RES="$WORK/results.txt"
: > "$RES"
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs); load before: $(cut -d' ' -f1-3 /proc/loadavg)" >&2
for rep in $(seq "$REPS"); do
  for w in 1 2; do
    echo "chute-hooke lammps $w $(lammps in.chute $w)" >> "$RES"
    echo "chute-hooke granflow $w $(granflow chute-hooke $w)" >> "$RES"
    echo "chute-hertz lammps $w $(lammps in.chute-hertz $w)" >> "$RES"
    echo "chute-hertz granflow $w $(granflow chute-hertz $w)" >> "$RES"
  done
  echo "repetition $rep/$REPS done (load $(cut -d' ' -f1 /proc/loadavg))" >&2
done
python3 - "$RES" "$STEPS" <<'PY'
import sys, collections
rows = collections.defaultdict(list)
for line in open(sys.argv[1]):
    p, code, w, t = line.split()
    rows[(p, code, int(w))].append(float(t))
steps = int(sys.argv[2]); n = 32000
print(f"| problem | workers | LAMMPS particle-steps/s | granflow particle-steps/s | granflow / LAMMPS | spread LAMMPS, granflow |")
print("|---|---|---|---|---|---|")
for p in ("chute-hooke", "chute-hertz"):
    for w in (1, 2):
        l, g = rows[(p, "lammps", w)], rows[(p, "granflow", w)]
        ls, gs = n * steps / min(l), n * steps / min(g)
        print(f"| {p} | {w} | {ls:.3e} | {gs:.3e} | {gs / ls:.2f} | {max(l)/min(l):.2f}, {max(g)/min(g):.2f} |")
PY
echo "($REPS repetitions of $STEPS steps, fastest run of each; load after: $(cut -d' ' -f1-3 /proc/loadavg))"
