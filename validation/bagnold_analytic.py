#!/usr/bin/env python3
"""The analytic steady mu(I) profile on an incline with a no-slip base, written as the
`--compare` CSV examples/incline/bagnold-analytic.csv (for examples/incline/mu-i-bagnold.toml).

Independent of granflow: the constants are those of Jop, Forterre & Pouliquen (2006, Nature
441:727, Eq. 2: mu(I) = mu_s + (mu_2 - mu_s)/(I_0/I + 1), glass beads mu_s = tan 20.9 deg,
mu_2 = tan 32.76 deg, I_0 = 0.279) with the linear dilatancy phi(I) = phi_max - (phi_max - phi_min) I
(GDR MiDi 2004; phi_max = 0.6, phi_min = 0.4), and the surface load of thesis Eq. 6.21a; no
granflow code or output is read.

Steady fully developed flow has tau/sigma_z = tan(theta) at every depth, so I = I_theta with
mu(I_theta) = tan(theta): I_theta = I_0 (tan(theta) - mu_s)/(mu_2 - tan(theta)), a uniform solid
fraction phi = phi(I_theta), sigma_z = rho g cos(theta) s(z) with
s(z) = phi (H - z) + (pi/6)(phi/phi_max)^(2/3) d (overburden plus the Eq. 6.21a load), and
gamma-dot = (I_theta/d) (sigma_z/rho)^(1/2). Integrating from the no-slip base:

    u(z) = (I_theta/d) (g cos(theta))^(1/2) (2/(3 phi)) [s(0)^(3/2) - s(z)^(3/2)].

Dimensionless as in granflow's profile.csv (thesis Eq. 6.22j): Z = z/H,
u_hat = u/(g H sin(theta))^(1/2), with H = h d (h = 39, nodes one diameter apart:
docs/thesis-conventions.md, "Node count and depth ratio"), theta = 25 deg, d = 1 mm,
g = 9.81 m/s^2 (rho cancels).

Run: python3 validation/bagnold_analytic.py            (compares with the committed CSV)
     python3 validation/bagnold_analytic.py --write    (prints the CSV to stdout, 15 digits)
Exit status 1 if the committed CSV differs by more than 1e-13 (relative) anywhere.
"""

import csv
import math
import os
import sys

THETA = math.radians(25.0)
H_OVER_D, D, G = 39.0, 0.001, 9.81
MU_S, MU_2, I_0 = math.tan(math.radians(20.9)), math.tan(math.radians(32.76)), 0.279
PHI_MAX, PHI_MIN = 0.6, 0.4


def rows():
    t = math.tan(THETA)
    i_theta = I_0 * (t - MU_S) / (MU_2 - t)
    phi = PHI_MAX - (PHI_MAX - PHI_MIN) * i_theta
    h = H_OVER_D * D
    load = math.pi / 6.0 * (phi / PHI_MAX) ** (2.0 / 3.0) * D
    s = lambda z: phi * (h - z) + load
    scale = math.sqrt(G * h * math.sin(THETA))
    out = []
    for k in range(21):
        z_hat = k / 20.0
        u = i_theta / D * math.sqrt(G * math.cos(THETA)) * 2.0 / (3.0 * phi) * (s(0.0) ** 1.5 - s(z_hat * h) ** 1.5)
        out.append((z_hat, phi, u / scale))
    return i_theta, out


def main():
    i_theta, computed = rows()
    if "--write" in sys.argv[1:]:
        print("Z,v_s,u_hat")
        for z, v, u in computed:
            print(f"{z:.15g},{v:.15g},{u:.15g}")
        return 0
    here = os.path.dirname(os.path.abspath(__file__))
    path = os.path.join(here, "..", "examples", "incline", "bagnold-analytic.csv")
    with open(path, newline="") as f:
        committed = [(float(r["Z"]), float(r["v_s"]), float(r["u_hat"])) for r in csv.DictReader(f)]
    print(f"mu_s = {MU_S!r}, mu_2 = {MU_2!r}, I_theta = {i_theta!r}, phi = {computed[0][1]!r}")
    ok = len(committed) == len(computed)
    worst = 0.0
    for (z, v, u), (zc, vc, uc) in zip(computed, committed):
        rel_u = abs(u - uc) / abs(uc) if uc != 0.0 else abs(u)  # the base row: u_hat = 0 exactly
        rel = max(abs(v - vc) / abs(vc), rel_u)
        worst = max(worst, rel)
        same = z == zc and rel <= 1e-13
        ok &= same
        print(f"Z = {z:<5} v_s {v:.15g} (csv {vc:.15g})  u_hat {u:.15g} (csv {uc:.15g})  {'ok' if same else 'MISMATCH'}")
    print(f"{len(computed)} rows, largest relative difference {worst:.2e}")
    print("the committed CSV is reproduced" if ok else "THE COMMITTED CSV IS NOT REPRODUCED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
