#!/usr/bin/env python3
"""Rows of docs/ring-shear.md's results table from `granflow dem ring-shear` runs.

Usage: python3 scripts/ring_shear_table.py RUNS_DIR CASE [CASE ...]
  RUNS_DIR/ring-table-CASE/summary.json for each CASE (e.g. 3.3-2, 3.4-1). Prints, per case,
  the thesis row (Table 3.3 or 3.4, typed from the thesis), granflow's row (value ± standard
  error) and the relative differences, as Markdown. Standard library only.
"""
import json
import sys

# Thesis Table 3.3: sigma_z (Pa), tau_xz (Pa), gamma_dot (1/s), e, H_s (cm), Sa^-1.
TABLE_3_3 = {
    1: (1290.2, 512.96, 29.83, 0.922, 8.3, 13.2),
    2: (1289.75, 510.56, 30.34, 0.922, 8.3, 12.8),
    3: (1290.41, 510.42, 31.16, 0.923, 8.3, 12.1),
    4: (1292.14, 540.8, 29.38, 0.922, 10.4, 13.7),
    5: (1293.05, 559.59, 28.74, 0.928, 12.5, 14.3),
    6: (1294.03, 551.38, 28.76, 0.92, 12.5, 14.3),
    7: (1293.28, 548.76, 29.41, 0.92, 12.5, 13.7),
    8: (1293.86, 568.48, 28.06, 0.944, 15.3, 15.0),
    9: (1294.87, 556.11, 28.44, 0.915, 15.1, 14.6),
    10: (149795, 59902, 639.6, 0.918, 5.19, 13.4),
    11: (149753, 60182, 656.3, 0.869, 5.07, 12.7),
    12: (149828, 59808, 665.1, 0.845, 5.01, 12.4),
    13: (149814, 59729, 670.5, 0.829, 4.97, 12.2),
}
# Thesis Table 3.4 (d = 5 mm): sigma_z (kPa), tau_xz (kPa), shear velocity gamma_dot d (m/s), e, Sa^-1.
TABLE_3_4 = {
    1: (149.75, 70.76, 5.97, 1.2, 3.83),
    2: (149.74, 69.57, 5.69, 1.07, 4.22),
    3: (149.70, 67.17, 5.01, 0.96, 5.45),
    4: (149.83, 59.81, 3.32, 0.84, 12.37),
}


def pm(j, key, digits, scale=1.0):
    err = j.get(key + "_err")
    v = j[key] * scale
    return f"{v:.{digits}f}" + (f" ± {err * scale:.{digits}f}" if err is not None else "")


def rel(a, b):
    return f"{100 * (a / b - 1):+.1f} %"


def main():
    runs, cases = sys.argv[1], sys.argv[2:]
    for case in cases:
        table, n = case.split("-")
        j = json.load(open(f"{runs}/ring-table-{case}/summary.json"))
        hs = j["height"]
        spheres = j["particles"] + j["plate_spheres"]
        steady = "yes" if j["steady_state_found"] else "no"
        steady += f" (from {j['steady_state_time']:.2f} s of {j['shearing_time']:.2f} s)"
        if table == "3.3":
            s, t, g, e, h, sa = TABLE_3_3[int(n)]
            print(f"| {case} | thesis | {s} | {t} | {g} | {e} | {h} | {sa} | | | | |")
            print(f"| | granflow | {pm(j, 'sigma_z', 1)} | {pm(j, 'tau_xz', 1)} | {pm(j, 'shear_rate', 2)} | "
                  f"{pm(j, 'void_ratio', 4)} | {100 * hs:.3f} | {pm(j, 'inverse_savage', 2)} | "
                  f"{pm(j, 'tau_xz_bottom', 1)} | {steady} | {j['steps'] * spheres:.2e} | {j['wall_seconds']:.0f} |")
            print(f"| | difference | {rel(j['sigma_z'], s)} | {rel(j['tau_xz'], t)} | {rel(j['shear_rate'], g)} | "
                  f"{rel(j['void_ratio'], e)} | {rel(100 * hs, h)} | {rel(j['inverse_savage'], sa)} | "
                  f"{rel(j['tau_xz_bottom'], j['tau_xz'])} vs top | σz/σ_a − 1 = {100 * j['sigma_z_deviation']:+.2f} % | | |")
        else:
            s, t, v, e, sa = TABLE_3_4[int(n)]
            print(f"| {case} | thesis | {s} | {t} | {v} | {e} | {sa} | | | |")
            print(f"| | granflow | {pm(j, 'sigma_z', 2, 1e-3)} | {pm(j, 'tau_xz', 2, 1e-3)} | "
                  f"{pm(j, 'shear_velocity', 3)} | {pm(j, 'void_ratio', 4)} | {pm(j, 'inverse_savage', 2)} | "
                  f"{steady} | {j['steps'] * spheres:.2e} | {j['wall_seconds']:.0f} |")
            print(f"| | difference | {rel(j['sigma_z'] * 1e-3, s)} | {rel(j['tau_xz'] * 1e-3, t)} | "
                  f"{rel(j['shear_velocity'], v)} | {rel(j['void_ratio'], e)} | {rel(j['inverse_savage'], sa)} | | | |")


if __name__ == "__main__":
    main()
