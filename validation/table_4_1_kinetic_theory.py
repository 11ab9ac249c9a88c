#!/usr/bin/env python3
"""Lun et al. (1984) kinetic theory, as printed in the thesis (Eq. 6.2c-f, 6.2l, 6.2n), against
the inverse Savage numbers of thesis Table 4.1, with the Table 6.1 parameters.

Independent of granflow: the equations are typed from thesis.txt (Sec. 6.2.1), the Table 4.1
rows are typed from thesis.txt (Ch. 4, "TABLE 4.1"); no granflow code or output is read.

In homogeneous steady collisional shear, sigma_z = rho g1 T (6.2a) and T = (g2/g5)(gd)^2 (6.2n),
so Sa^-1 = sigma_z/(rho (gd)^2) = g1 g2 / g5, a function of e (with v_s^m, eps) only.

Checks the numbers cited by crates/granflow-rheology/tests/thesis_table_4_1.rs (module doc,
"Result") and docs/models.md ("Agreement with the thesis's DEM: Table 4.1"), to the digits they
are printed with. Exit status 1 if any differs.

Run: python3 validation/table_4_1_kinetic_theory.py
"""

import math
import sys

PI = math.pi


def g0(vs, vsm):
    """Radial distribution at contact, Eq. 6.2f (Johnson & Jackson 1987)."""
    return 1.0 / (1.0 - (vs / vsm) ** (1.0 / 3.0))


def g1(vs, eps, vsm):
    """Eq. 6.2c: g1 = v_s + 4 eta v_s^2 g0."""
    eta = 0.5 * (1.0 + eps)  # Eq. 6.2e
    return vs + 4.0 * eta * vs * vs * g0(vs, vsm)


def g2(vs, eps, vsm):
    """Eq. 6.2d (64/25 in the last term: docs/thesis-conventions.md, "The 64/25 of g2")."""
    eta = 0.5 * (1.0 + eps)
    g = g0(vs, vsm)
    bracket = (
        1.0 / (eta * (2.0 - eta)) / g
        + 8.0 / 5.0 * (3.0 * eta - 1.0) / (2.0 - eta) * vs
        + 64.0 / 25.0 * eta * ((3.0 * eta - 2.0) / (2.0 - eta) + 12.0 / PI) * vs * vs * g
    )
    return 5.0 * math.sqrt(PI) / 96.0 * bracket


def g5(vs, eps, vsm):
    """Eq. 6.2l: g5 = 48/sqrt(pi) eta (1 - eta) v_s^2 g0."""
    eta = 0.5 * (1.0 + eps)
    return 48.0 / math.sqrt(PI) * eta * (1.0 - eta) * vs * vs * g0(vs, vsm)


def inverse_savage_kt(e, eps, vsm):
    vs = 1.0 / (1.0 + e)  # e = (1 - v_s)/v_s
    return g1(vs, eps, vsm) * g2(vs, eps, vsm) / g5(vs, eps, vsm)


def void_ratio_at(target, eps, vsm, lo, hi):
    """The e at which g1 g2/g5 = target (bisection; Sa^-1_KT decreases with e here)."""
    f = lambda e: inverse_savage_kt(e, eps, vsm) - target
    flo, fhi = f(lo), f(hi)
    assert flo * fhi < 0, (lo, hi, flo, fhi)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        fm = f(mid)
        if (fm < 0) == (flo < 0):
            lo, flo = mid, fm
        else:
            hi = mid
    return 0.5 * (lo + hi)


# Thesis Table 4.1: case, e, sigma_z (Pa), d (mm), gamma-dot (1/s), rho (kg/m^3), printed Sa^-1.
TABLE_4_1 = [
    ("A", 0.984, 966, 1, 373.2, 1095, 6.334),
    ("B", 0.999, 950, 1, 380.1, 1095, 6.008),
    ("C", 0.999, 984, 40, 9.537, 1095, 6.175),
    ("D", 0.993, 24120, 1, 1998, 1095, 5.518),
    ("E", 0.985, 24906, 40, 49.52, 1095, 5.797),
    ("F", 0.988, 25115, 40, 31.97, 2650, 5.795),
]

# Thesis Table 6.1 kinetic-theory parameters.
VSM, EPS = 0.61, 0.81
EPS_DEM = 0.75  # restitution of the DEM particles (Sec. 6.2.1)

# Cited numbers: percent differences (thesis_table_4_1.rs and docs/models.md, one decimal), the
# kinetic-theory Sa^-1 column of docs/models.md (three decimals), and the docs' void-ratio
# offsets (three decimals).
CITED_PERCENT = {"A": 3.2, "B": 3.5, "C": 0.7, "D": 14.9, "E": 12.4, "F": 11.3}
CITED_KT = {"A": 6.535, "B": 6.219, "C": 6.219, "D": 6.342, "E": 6.513, "F": 6.448}
CITED_EPS_075_BELOW = (17, 28)  # "17-28 % below" (whole percent)
CITED_LOOSER_1KPA = (0.002, 0.011)  # cases B, C (and A): "0.002-0.011 looser at 1 kPa"
CITED_LOOSER_25KPA = (0.033, 0.045)  # cases D, E, F: "0.033-0.045 looser at 25 kPa"


def main():
    ok = True

    def check(what, computed, cited, digits):
        nonlocal ok
        same = round(computed, digits) == round(cited, digits)
        ok &= same
        print(f"  {what:<40} computed {computed:.{digits + 3}f}  cited {cited}  {'ok' if same else 'MISMATCH'}")

    print(f"Table 4.1 against Lun et al. (1984), v_s^m = {VSM}, eps = {EPS} (Table 6.1)")
    below = []
    looser = {}
    for name, e, sz, d_mm, rate, rho, sa_printed in TABLE_4_1:
        gd = rate * d_mm * 1e-3
        sa_own = sz / (rho * gd * gd)
        kt = inverse_savage_kt(e, EPS, VSM)
        pct = 100.0 * (kt / sa_printed - 1.0)
        kt75 = inverse_savage_kt(e, EPS_DEM, VSM)
        below.append(100.0 * (1.0 - kt75 / sa_printed))
        e_kt = void_ratio_at(sa_own, EPS, VSM, 0.7, 1.5)
        looser[name] = e_kt - e
        print(f"case {name}: e = {e}, Sa^-1 printed {sa_printed} (from its columns {sa_own:.4f}), "
              f"KT {kt:.5f} ({pct:+.3f} %), KT with eps = 0.75: {kt75:.4f}; "
              f"KT void ratio at the case's sigma_z and gd: {e_kt:.5f} ({e_kt - e:+.5f})")
        check(f"case {name} KT Sa^-1", kt, CITED_KT[name], 3)
        check(f"case {name} difference (%)", pct, CITED_PERCENT[name], 1)
        if abs(math.log10(kt / sa_printed)) > 0.1 or kt <= sa_printed:
            ok = False
            print(f"  case {name}: KT not within a tenth of a decade above the point: MISMATCH")
    dem = [b for (row, b) in zip(TABLE_4_1, below) if row[0] != "A"]
    print(f"eps = 0.75, DEM cases B-F: KT below the points by {min(dem):.2f} .. {max(dem):.2f} %")
    check("eps = 0.75: smallest shortfall (%)", min(dem), CITED_EPS_075_BELOW[0], 0)
    check("eps = 0.75: largest shortfall (%)", max(dem), CITED_EPS_075_BELOW[1], 0)
    low = [looser[c] for c in ("A", "B", "C")]
    high = [looser[c] for c in ("D", "E", "F")]
    print(f"KT void ratio looser: {min(low):.4f} .. {max(low):.4f} at ~1 kPa (A-C), "
          f"{min(high):.4f} .. {max(high):.4f} at ~25 kPa (D-F)")
    check("looser at 1 kPa, smallest", min(low), CITED_LOOSER_1KPA[0], 3)
    check("looser at 1 kPa, largest", max(low), CITED_LOOSER_1KPA[1], 3)
    check("looser at 25 kPa, smallest", min(high), CITED_LOOSER_25KPA[0], 3)
    check("looser at 25 kPa, largest", max(high), CITED_LOOSER_25KPA[1], 3)
    print("all cited numbers reproduced" if ok else "SOME CITED NUMBERS ARE NOT REPRODUCED")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
