#!/usr/bin/env bash
# Side-by-side throughput of granflow and LAMMPS on the chute benchmark, in one run on this
# machine: LAMMPS bench/in.chute (gran/hooke/history) and in.chute-hertz (pair granular,
# Hertz-Mindlin, SI-scaled state) against `granflow dem bench chute-hooke` / `chute-hertz`, with
# 1 and 2 workers (LAMMPS: MPI ranks; granflow: threads). Runs alternate between the codes and
# repeat REPS times; the table gives the fastest run and the spread (slowest/fastest).
#
# Also the clump benchmark: `granflow dem bench clumps` (thesis angular clumps, a dense packing
# on a floor) against LAMMPS fix rigid/small on the same state (bench/lammps/in.clumps, reading
# the data file granflow writes with --write-data), at CLUMPS clumps (each a list, default
# "1000 13330": the small size and the ring-shear size of thesis Sec. 3.3.2).
#
# Usage: DATA=path/to/data.chute.gz bench/lammps/compare.sh   (env: REPS=3 STEPS=1000; DATA is
#        LAMMPS's bench/data.chute (gzipped or not), with LAMMPS's bench/in.chute beside it;
#        neither is shipped with granflow; GF=path/to/granflow runs that binary instead of
#        building this checkout's)
#        ONLY=clumps bench/lammps/compare.sh   (the clump rows only; needs no DATA;
#        env CLUMPS="1000 13330", CLUMP_STEPS=STEPS)
#        ONLY=chute   the chute rows only.
#        ONLY=plane-shear   the plane-shear cell rows only (needs no DATA; env PLANE_STEPS=STEPS):
#        `granflow dem bench plane-shear` (thesis Table 3.2 case C, 912 spheres, timed in its
#        shearing phase) against bench/lammps/in.plane-shear on the state granflow writes.
# The Hertz rows compare different dashpots (granflow: PFC form of thesis Eq. 3.3; LAMMPS:
# damping tsuji): see docs/dem.md, "Performance".
# Needs: lmp (Debian package lammps), mpirun (for 2 ranks), python3, cargo.
set -euo pipefail
cd "$(dirname "$0")/../.."
REPS=${REPS:-3}
STEPS=${STEPS:-1000}
DATA=${DATA:-}
ONLY=${ONLY:-all}
CLUMPS=${CLUMPS:-1000 13330}
CLUMP_STEPS=${CLUMP_STEPS:-$STEPS}
PLANE_STEPS=${PLANE_STEPS:-$STEPS}
case "$ONLY" in all|chute|clumps|plane-shear) ;; *) echo "ONLY=$ONLY: expected all, chute, clumps or plane-shear" >&2; exit 1;; esac
CHUTE=0; CLUMP=0; PLANE=0
[ "$ONLY" = all ] || [ "$ONLY" = chute ] && CHUTE=1
[ "$ONLY" = all ] || [ "$ONLY" = clumps ] && CLUMP=1
[ "$ONLY" = all ] || [ "$ONLY" = plane-shear ] && PLANE=1
if [ $CHUTE = 1 ] && [ ! -f "$DATA" ]; then
  echo "data file '$DATA' not found (set DATA=, or ONLY=clumps for the clump rows alone)" >&2; exit 1
fi
for n in $CLUMPS; do
  [[ "$n" =~ ^[1-9][0-9]*$ ]] || { echo "CLUMPS: '$n' is not a count of clumps (1 or more)" >&2; exit 1; }
done
command -v lmp >/dev/null || { echo "lmp not found: apt-get install -y lammps" >&2; exit 1; }
if [ -z "${GF:-}" ]; then
  cargo build --release --quiet -p granflow-cli
  GF=${CARGO_TARGET_DIR:-$PWD/target}/release/granflow
fi
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
if [ $CHUTE = 1 ]; then
  zcat -f "$DATA" > "$WORK/data.chute"
  python3 bench/lammps/scale_chute.py "$WORK/data.chute" "$WORK/data.chute.si"
  sed "s/^run.*/run $STEPS/" "$(dirname "$DATA")/in.chute" > "$WORK/in.chute"
  cp bench/lammps/in.chute-hertz "$WORK/"
  # The Hertz time step granflow uses (0.25 x Rayleigh), passed to LAMMPS.
  DT=$("$GF" dem bench chute-hertz --data "$WORK/data.chute" --steps 1 | python3 -c 'import json,sys; print(repr(json.load(sys.stdin)["time_step"]))')
fi
if [ $CLUMP = 1 ]; then
  cp bench/lammps/in.clumps "$WORK/"
  for n in $CLUMPS; do
    # The state granflow's clock starts from, written for LAMMPS, and granflow's dt and skin.
    "$GF" dem bench clumps --clumps "$n" --steps 1 --write-data "$WORK/data.clumps.$n" > "$WORK/clumps.$n.json"
    python3 - "$WORK/clumps.$n.json" >&2 <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
print(f"clumps {j['clumps']}: {j['spheres']} spheres, dt {j['time_step']:.4e} s, skin {j['skin']:.3e} m, "
      f"{100 * j['clumps_in_contact_at_start']:.0f} % of the clumps touching at the start")
PY
  done
fi
if [ $PLANE = 1 ]; then
  cp bench/lammps/in.plane-shear "$WORK/"
  "$GF" dem bench plane-shear --steps 1 --write-data "$WORK/data.plane-shear" > "$WORK/plane.json"
fi
jget() { python3 -c "import json,sys; print(repr(json.load(open(sys.argv[1]))[sys.argv[2]]))" "$1" "$2"; }

lammps() { # input workers [extra -var pairs] -> loop seconds
  local input=$1 w=$2; shift 2
  local cmd=(lmp -in "$input" -log none -var nsteps "$STEPS" "$@")
  [ -n "${DT:-}" ] && [ "$input" = in.chute-hertz ] && cmd+=(-var dt "$DT")
  if [ "$w" -gt 1 ]; then cmd=(mpirun -np "$w" --oversubscribe "${cmd[@]}"); fi
  local out
  out=$( (cd "$WORK" && "${cmd[@]}" 2>&1) ) || true
  local t
  t=$(awk '/^Loop time of/{print $4}' <<< "$out")
  [ -n "$t" ] || { echo "LAMMPS failed ($input, $w workers):" >&2; tail -20 <<< "$out" >&2; return 1; }
  echo "$t"
}
lammps_clumps() { # clumps workers -> loop seconds
  local j="$WORK/clumps.$1.json"
  STEPS=$CLUMP_STEPS lammps in.clumps "$2" -var data "data.clumps.$1" -var dt "$(jget "$j" time_step)" -var skin "$(jget "$j" skin)"
}
granflow_clumps() { # clumps threads -> wall seconds
  "$GF" dem bench clumps --clumps "$1" --steps "$CLUMP_STEPS" --threads "$2" \
    | python3 -c 'import json,sys; print(json.load(sys.stdin)["wall_seconds"])'
}
lammps_plane() { # workers -> loop seconds
  local j="$WORK/plane.json"
  STEPS=$PLANE_STEPS lammps in.plane-shear "$1" -var data data.plane-shear -var dt "$(jget "$j" time_step)" \
    -var skin "$(jget "$j" skin)" -var vbottom "$(jget "$j" bottom_velocity)" -var fz "$(jget "$j" top_load_per_sphere)"
}
granflow_plane() { # threads -> wall seconds
  "$GF" dem bench plane-shear --steps "$PLANE_STEPS" --threads "$1" \
    | python3 -c 'import json,sys; print(json.load(sys.stdin)["wall_seconds"])'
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
    if [ $CHUTE = 1 ]; then
      echo "chute-hooke lammps $w $(lammps in.chute $w)" >> "$RES"
      echo "chute-hooke granflow $w $(granflow chute-hooke $w)" >> "$RES"
      echo "chute-hertz lammps $w $(lammps in.chute-hertz $w)" >> "$RES"
      echo "chute-hertz granflow $w $(granflow chute-hertz $w)" >> "$RES"
    fi
    if [ $PLANE = 1 ]; then
      t=$(lammps_plane $w)
      echo "plane-shear lammps $w $t" >> "$RES"
      t=$(granflow_plane $w)
      echo "plane-shear granflow $w $t" >> "$RES"
    fi
    if [ $CLUMP = 1 ]; then
      for n in $CLUMPS; do
        t=$(lammps_clumps "$n" $w)   # set -e: a failed run stops the script here
        echo "clumps-$n lammps $w $t" >> "$RES"
        t=$(granflow_clumps "$n" $w)
        echo "clumps-$n granflow $w $t" >> "$RES"
      done
    fi
  done
  echo "repetition $rep/$REPS done (load $(cut -d' ' -f1-3 /proc/loadavg))" >&2
done
if [ $CHUTE = 1 ]; then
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
fi
if [ $CLUMP = 1 ]; then
# Particle-steps counted in member spheres (as LAMMPS counts atoms), and clump-steps.
python3 - "$RES" "$CLUMP_STEPS" "$WORK" $CLUMPS <<'PY'
import sys, json, collections
rows = collections.defaultdict(list)
for line in open(sys.argv[1]):
    p, code, w, t = line.split()
    rows[(p, code, int(w))].append(float(t))
steps = int(sys.argv[2])
print("| clumps (spheres) | workers | LAMMPS sphere-steps/s | granflow sphere-steps/s | LAMMPS clump-steps/s | granflow clump-steps/s | granflow / LAMMPS | spread LAMMPS, granflow |")
print("|---|---|---|---|---|---|---|---|")
for n in sys.argv[4:]:
    j = json.load(open(f"{sys.argv[3]}/clumps.{n}.json"))
    nb, ns = j["clumps"], j["spheres"]
    for w in (1, 2):
        l, g = rows[(f"clumps-{n}", "lammps", w)], rows[(f"clumps-{n}", "granflow", w)]
        lt, gt = min(l), min(g)
        print(f"| {nb} ({ns}) | {w} | {ns * steps / lt:.3e} | {ns * steps / gt:.3e} | {nb * steps / lt:.3e} | "
              f"{nb * steps / gt:.3e} | {lt / gt:.2f} | {max(l)/min(l):.2f}, {max(g)/min(g):.2f} |")
PY
fi
if [ $PLANE = 1 ]; then
# Simulated seconds per wall second: the same Δt in both, so this is the step-rate ratio.
python3 - "$RES" "$PLANE_STEPS" "$WORK/plane.json" <<'PY'
import sys, json, collections
rows = collections.defaultdict(list)
for line in open(sys.argv[1]):
    p, code, w, t = line.split()
    rows[(p, code, int(w))].append(float(t))
steps = int(sys.argv[2]); j = json.load(open(sys.argv[3]))
dt, n = j["time_step"], j["particles"]
print(f"| plane-shear ({n} spheres, dt {dt:.3e} s) | workers | LAMMPS simulated s / wall s | granflow simulated s / wall s | granflow / LAMMPS | spread LAMMPS, granflow |")
print("|---|---|---|---|---|---|")
for w in (1, 2):
    l, g = rows[("plane-shear", "lammps", w)], rows[("plane-shear", "granflow", w)]
    print(f"| | {w} | {steps * dt / min(l):.4f} | {steps * dt / min(g):.4f} | {min(l) / min(g):.2f} | {max(l)/min(l):.2f}, {max(g)/min(g):.2f} |")
PY
fi
echo "($REPS repetitions of $STEPS steps (clumps: $CLUMP_STEPS, plane-shear: $PLANE_STEPS), fastest run of each; load after: $(cut -d' ' -f1-3 /proc/loadavg))"
