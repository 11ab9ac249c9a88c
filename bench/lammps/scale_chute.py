#!/usr/bin/env python3
"""Writes the LAMMPS chute data file (LJ units, d = 1) scaled to SI units for a sphere diameter
d (default 0.04 m): lengths x d, velocities x sqrt(g d), spins x sqrt(g/d), density -> rho.
Usage: scale_chute.py IN_DATA OUT_DATA [d] [rho] [g]  (IN may be .gz)"""
import gzip
import math
import sys

src, dst = sys.argv[1], sys.argv[2]
d = float(sys.argv[3]) if len(sys.argv) > 3 else 0.04
rho = float(sys.argv[4]) if len(sys.argv) > 4 else 1095.0
g = float(sys.argv[5]) if len(sys.argv) > 5 else 9.81
vs, ws = math.sqrt(g * d), math.sqrt(g / d)
opener = gzip.open if src.endswith(".gz") else open
with opener(src, "rt") as f:
    lines = f.read().split("\n")
out = []
section = None
for line in lines:
    w = line.split()
    if not w:
        out.append(line)
        continue
    if w[0] in ("Atoms", "Velocities"):
        section = w[0]
        out.append(line)
        continue
    if section is None:
        if len(w) == 4 and w[2].endswith("lo") and w[3].endswith("hi"):
            out.append(f"{float(w[0]) * d:.10g} {float(w[1]) * d:.10g} {w[2]} {w[3]}")
        else:
            out.append(line)
    elif section == "Atoms":
        i, t, dia, _rho = w[0], w[1], float(w[2]), w[3]
        x = [float(v) * d for v in w[4:7]]
        rest = " ".join(w[7:])
        out.append(f"{i} {t} {dia * d:.10g} {rho:.10g} {x[0]:.10g} {x[1]:.10g} {x[2]:.10g} {rest}".rstrip())
    else:
        i = w[0]
        v = [float(x) * vs for x in w[1:4]]
        o = [float(x) * ws for x in w[4:7]]
        out.append(f"{i} " + " ".join(f"{x:.10g}" for x in v + o))
with open(dst, "w") as f:
    f.write("\n".join(out))
