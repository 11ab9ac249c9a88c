#!/usr/bin/env python3
"""Smallest root F1 in (0, 1) of thesis Eq. 6.16 (the stress-coefficient model, Sec. 6.3.2) with
the Table 6.3 parameters and rho = 1095 kg/m^3 (polystyrene beads, Table 4.1), by a fine scan.

Independent of granflow: the equations are typed from thesis.txt (Eq. 6.2c-f, 6.2l, 6.7c, 6.7f,
6.8a-b, 6.9c, 6.9e, 6.10, 6.12b, 6.14, 6.15, 6.16); no granflow code or output is read. The root
is the first sign change of G(F1) = RHS(6.16) - beta1(6.15) on a uniform scan of (0, 1) with
step 5e-6 (2*10^5 points), then bisected to 1e-15 inside that step. The physical branch is the
smallest root (docs/thesis-conventions.md, "The root of Eq. 6.16 for F1"); the right-hand side
is real only while X = sqrt(rho) gd tau_xz - beta2 tau_f(e) I*_cs sqrt(tau_xz) > 0, so the scan
stops where X <= 0.

Eq. 6.16 was also re-derived here from Eq. 6.9d, 6.13c and 6.14 with T_c = g2(e_c)/g5(e_c) (gd_c)^2
and gd_cs = I*_cs sqrt(tau_xz/rho): beta1^(9/2) = F1 g2c^(3/2) g5c^(-1/2) g5^(3/2) X^2 /
(g2^(9/2) rho^3 gd^6), which is the printed form; g2c = min(g2(e*), g2(e)) and
g5c = min(g5(e*), g5(e)) as printed (= g2, g5 at e_c = max(e, e*), Eq. 6.10a).

Checks the reference roots cited in crates/granflow-rheology/src/models/stress_coefficient.rs
(test smallest_roots_match_an_independent_fine_scan), to the test's 1e-8. Exit status 1 if any
differs. (Earlier versions cited the scan points at the upper end of each bracket, the first scan
point past the sign change; the bisected roots printed here are within one step below them.)

Run: python3 validation/stress_coefficient_f1_roots.py
"""

import math
import sys

PI = math.pi

# Thesis Table 6.3.
GAMMA, LAM, MU_CS, EPS, VSM, E_STAR, I_CS = 0.85, 0.027, 0.34, 0.81, 0.61, 0.85, 1e-5
M1, M2, M3, M4, M5 = 0.01, 250.0, 0.5, 1.0, 0.027
RHO = 1095.0

# (e, gd in m/s, cited root) from stress_coefficient.rs: the bisected roots of this script to
# eight decimals; the test asserts |F1 - root| <= 1e-8 (the rounding of the eighth decimal).
CITED = [(0.65, 0.0247, 0.01976274), (0.70, 0.0247, 0.00032597), (0.75, 0.0247, 0.00064223), (0.8, 0.0247, 0.04281961)]
TOL = 1e-8


def vs_of(e):
    return 1.0 / (1.0 + e)  # Eq. 6.10b


def g0(vs):
    return 1.0 / (1.0 - (vs / VSM) ** (1.0 / 3.0))  # Eq. 6.2f


ETA = 0.5 * (1.0 + EPS)  # Eq. 6.2e


def g2(vs):  # Eq. 6.2d
    g = g0(vs)
    return 5.0 * math.sqrt(PI) / 96.0 * (
        1.0 / (ETA * (2.0 - ETA)) / g
        + 8.0 / 5.0 * (3.0 * ETA - 1.0) / (2.0 - ETA) * vs
        + 64.0 / 25.0 * ETA * ((3.0 * ETA - 2.0) / (2.0 - ETA) + 12.0 / PI) * vs * vs * g
    )


def g5(vs):  # Eq. 6.2l
    return 48.0 / math.sqrt(PI) * ETA * (1.0 - ETA) * vs * vs * g0(vs)


def beta1_615(e, gd):  # Eq. 6.15; switch 1 for e < e*, 0 for e >= e* (docs/thesis-conventions.md)
    rate = M1 + M2 * gd ** M3
    switch = 1.0 if e < E_STAR else 0.0
    return (rate + switch * M4 * math.exp((E_STAR - e) / M5)) / rate


def residual(f1, e, gd):
    """G(F1) = RHS of Eq. 6.16 - beta1, or None where X <= 0 (RHS not real)."""
    vs, vstar = vs_of(e), vs_of(E_STAR)
    b1 = beta1_615(e, gd)
    t = b1 * g2(vs) / g5(vs) * gd * gd  # Eq. 6.14
    tau_kc = RHO * g2(vs) * gd * math.sqrt(t)  # Eq. 6.8b
    tau_f = MU_CS * 10.0 ** ((GAMMA - e) / LAM)  # Eq. 6.7c, 6.7f
    e_cs = min(E_STAR, (1.0 - f1) / (vs - min(vs, vstar) * f1) - 1.0)  # Eq. 6.12b
    b2 = (1.0 - f1) * 10.0 ** ((e - e_cs) / LAM)  # Eq. 6.9e
    tau = b2 * tau_f + b1 * tau_kc  # Eq. 6.9c
    x = math.sqrt(RHO) * gd * tau - b2 * tau_f * I_CS * math.sqrt(tau)
    if x <= 0.0:
        return None
    g2c, g5c = min(g2(vstar), g2(vs)), min(g5(vstar), g5(vs))
    num = (f1 ** (2.0 / 3.0) * g2c * g5(vs)) ** (1.0 / 3.0) * x ** (4.0 / 9.0)
    den = g2(vs) * g5c ** (1.0 / 9.0) * (RHO * gd * gd) ** (2.0 / 3.0)
    return num / den - b1


def smallest_root(e, gd, step=5e-6):
    n = round(1.0 / step)
    prev_f, prev_g = None, None
    for k in range(1, n):
        f = k * step
        g = residual(f, e, gd)
        if g is None:
            return None, f"X <= 0 at F1 = {f} before any sign change"
        if prev_g is not None and (g > 0) != (prev_g > 0):
            lo, hi, glo = prev_f, f, prev_g
            for _ in range(200):
                mid = 0.5 * (lo + hi)
                gm = residual(mid, e, gd)
                if (gm > 0) == (glo > 0):
                    lo, glo = mid, gm
                else:
                    hi = mid
                if hi - lo < 1e-15:
                    break
            return 0.5 * (lo + hi), f"sign change in ({prev_f:.6f}, {f:.6f})"
        prev_f, prev_g = f, g
    return None, "no sign change in (0, 1)"


def main():
    ok = True
    print("Eq. 6.16, Table 6.3, rho = 1095 kg/m^3: smallest root F1 by a 5e-6 scan of (0, 1)")
    for e, gd, cited in CITED:
        vs, vstar = vs_of(e), vs_of(E_STAR)
        # The printed min(...) equals g at e_c = max(e, e*) (Eq. 6.10a) for these states.
        assert min(g2(vstar), g2(vs)) == g2(vs_of(max(e, E_STAR)))
        assert min(g5(vstar), g5(vs)) == g5(vs_of(max(e, E_STAR)))
        root, how = smallest_root(e, gd)
        if root is None:
            ok = False
            print(f"e = {e}, gd = {gd}: {how}; cited {cited}: MISMATCH")
            continue
        same = abs(root - cited) <= TOL
        ok &= same
        print(f"e = {e:.2f}, gd = {gd}: F1 = {root:.8f} ({how}); cited {cited}; "
              f"|diff| = {abs(root - cited):.2e} {'<=' if same else '>'} {TOL}  {'ok' if same else 'MISMATCH'}")
    print("all cited roots reproduced" if ok else "SOME CITED ROOTS ARE NOT REPRODUCED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
