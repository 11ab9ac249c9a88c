#!/usr/bin/env python3
"""The roofline of the engine's passes (docs/dem.md, "Roofline").

Reads the JSON line of `granflow dem bench machine` (this machine's ceilings) and of one or more
`granflow dem bench PROBLEM` runs of a binary built with `--features pass-timing` (time, items
and per-item operations and bytes of each pass), prints a Markdown table (per pass: time per
step, GF/s, intensity, the share of the compute peak and of the bandwidth ceiling) and draws
the roofline (SVG, and PNG beside it).

    python3 bench/roofline.py --machine machine.json --out docs/figures/roofline chute-hertz.json chute-hooke.json

Needs matplotlib for the figure (without it, only the table).
"""

import argparse
import json
import sys


def load(path):
    with open(path) as f:
        return json.loads(f.read().strip().splitlines()[-1])


def rows_of(run):
    """(pass, item, seconds per step, items per step, GF/s, flops/item, bytes/item streamed, gathered)."""
    steps = run["steps"]
    passes = run.get("passes")
    if not passes:
        sys.exit(f"{run['problem']}: no pass times (build granflow with --features pass-timing)")
    out = []
    for p in passes["timed"]:
        cost = p["cost_per_item"]
        per_step = p["seconds"] / steps
        items = p["items"] / steps
        if cost is None or p["seconds"] == 0:
            out.append((p["pass"], p["item"], per_step, items, None, None, None, None, None))
            continue
        flops = p["flops_per_item"]
        gflops = flops * p["items"] / p["seconds"] * 1e-9
        out.append((p["pass"], p["item"], per_step, items, gflops, flops, cost["streamed_bytes"], cost["gathered_bytes"],
                    cost["operations"]))
    return out, passes["untimed_seconds"] / steps


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--machine", required=True)
    ap.add_argument("--out", help="figure path without extension")
    ap.add_argument("runs", nargs="+")
    a = ap.parse_args()
    m = load(a.machine)
    peaks = m["peak_gigaflops"]
    triad = m["triad"]
    levels = ["L1", "L2", "L3", "memory"][: len(triad)]
    print("Ceilings (one thread): " + ", ".join(
        f"{k} {v:.1f} GF/s" for k, v in peaks.items()) + "; triad " + ", ".join(
        f"{lv} ({t['working_set_bytes'] / 2**20:.2g} MiB) {t['gigabytes_per_second']:.1f} GB/s" for lv, t in zip(levels, triad)))
    print()
    print("| problem | pass | item | items/step | ms/step | GF/s | flops/item | bytes/item (streamed + gathered) | flops/byte | GB/s (all bytes) | share of SSE2 peak | share of L3 / memory triad |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    series = []
    l3 = triad[2]["gigabytes_per_second"] if len(triad) > 2 else None
    mem = triad[-1]["gigabytes_per_second"]
    sse2 = peaks["sse2_mul_add"]
    for path in a.runs:
        run = load(path)
        rows, untimed = rows_of(run)
        total = sum(r[2] for r in rows) + untimed
        for (name, item, per_step, items, gf, flops, sb, gb, ops) in rows:
            if gf is None:
                print(f"| {run['problem']} | {name} | {item} | {items:.4g} | {per_step * 1e3:.3f} | – | – | – | – | – | – | – |")
                continue
            b = sb + gb
            gbs = b * items / per_step * 1e-9
            ai = flops / b
            share_l3 = f"{gbs / l3:.0%}" if l3 else "–"
            print(f"| {run['problem']} | {name} | {item} | {items:.4g} | {per_step * 1e3:.3f} | {gf:.2f} | {flops} | {sb:.0f} + {gb:.0f} | {ai:.2f} | {gbs:.1f} | {gf / sse2:.0%} | {share_l3} / {gbs / mem:.0%} |")
            # The bound of the pass's square roots and divisions alone (SSE2, one unit for both).
            slow = ops["sqrt"] / (peaks["sse2_sqrt"] * 1e9) + ops["div"] / (peaks["sse2_div"] * 1e9)
            bound = flops / slow * 1e-9 if slow > 0 else None
            if bound:
                print(f"|  | ↳ bound of its {ops['sqrt']} √ and {ops['div']} ÷ alone | | | {items * slow * 1e3:.3f} | {bound:.1f} | | | | | {gf / bound:.0%} of it | |")
            series.append((run["problem"], name, ai, gf, bound))
        print(f"| {run['problem']} | (untimed) | | | {untimed * 1e3:.3f} | | | | | | | |")
        print(f"| {run['problem']} | **step** | | | {total * 1e3:.3f} | | | | | | | |")
    if not a.out:
        return
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        sys.exit("matplotlib is needed for the figure (pip install matplotlib)")
    fig, ax = plt.subplots(figsize=(7.5, 5))
    xs = [10 ** (k / 20) for k in range(-40, 41)]
    for lv, t in zip(levels, triad):
        bw = t["gigabytes_per_second"]
        top = max(peaks.values())
        ax.plot([x for x in xs if bw * x <= top], [bw * x for x in xs if bw * x <= top], "--", lw=1,
                label=f"{lv} triad {bw:.0f} GB/s")
    for k, v in peaks.items():
        if k in ("sse2_sqrt", "sse2_div"):
            continue
        ax.axhline(v, lw=1, color="k", alpha=0.3 + 0.5 * (k == "sse2_mul_add"))
        ax.text(xs[0] * 1.1, v * 1.08, f"{k.replace('_', ' ')} {v:.1f} GF/s", fontsize=7)
    drawn = set()
    for (prob, name, ai, gf, bound) in series:
        if bound and name not in drawn:
            drawn.add(name)
            ax.plot([ai / 2.5, ai * 2.5], [bound, bound], ":", color="k", lw=1.5)
            ax.text(ai * 2.7, bound, f"{name}: √ and ÷ alone", fontsize=7, va="center")
    markers = {"kick-drift": "o", "distance-sweep": "s", "contact-sweep": "^", "finish": "D"}
    problems = sorted({s[0] for s in series})
    colors = {p: c for p, c in zip(problems, ["C0", "C3", "C2", "C4"])}
    for (prob, name, ai, gf, _) in series:
        ax.loglog([ai], [gf], markers.get(name, "x"), color=colors[prob], ms=7, label=f"{prob}: {name}")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(xs[0], xs[-1])
    ax.set_xlabel("arithmetic intensity (flops per byte, streamed + gathered)")
    ax.set_ylabel("GF/s (one thread)")
    ax.set_title("granflow engine passes on this machine's roofline")
    ax.legend(fontsize=7, loc="lower right")
    ax.grid(True, which="both", alpha=0.2)
    fig.tight_layout()
    fig.savefig(a.out + ".svg")
    fig.savefig(a.out + ".png", dpi=110)
    print(f"\nwrote {a.out}.svg and {a.out}.png")


if __name__ == "__main__":
    main()
