"""The four planes of the extended critical-state framework for the stress-coefficient model
(thesis Sec. 5.2 and Fig. 6.5: void ratio e against σz, μ, I and Sa⁻¹ at the shear velocities of
its DEM campaign), drawn with matplotlib from granflow's Python package.

    pip install ./crates/granflow-py matplotlib
    python examples/python/framework_planes.py --out out/python   # writes framework_planes.png
"""

import argparse
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import granflow  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/python", help="output folder")
    ap.add_argument("--model", default="stress-coefficient")
    ap.add_argument("--preset", default="table-6.3")
    args = ap.parse_args()
    e = np.arange(0.60, 1.30 + 1e-9, 0.005)
    gd = np.array([0.0247, 0.247, 0.443, 1.0, 2.5, 5.0, 10.0])
    planes = granflow.framework(args.model, args.preset, e, gd)[args.model]
    fig, axes = plt.subplots(1, 4, figsize=(16, 4.5), sharey=True)
    for (key, label, log), ax in zip(
        [("sigma_z", "σz (Pa)", True), ("mu", "μ = τxz/σz", False), ("I", "inertial number I", True),
         ("inverse_savage_number", "Sa⁻¹ = σz/(ρ(γ̇d)²)", True)],
        axes,
    ):
        for j, v in enumerate(gd):
            ok = planes["valid"][j]
            ax.plot(planes[key][j][ok], e[ok], label=f"γ̇d = {v:g} m/s")
        ax.set_xlabel(label)
        if log:
            ax.set_xscale("log")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("void ratio e")
    axes[0].legend(fontsize=7)
    fig.suptitle(f"{args.model}, preset {args.preset} (granflow {granflow.__version__})")
    fig.tight_layout()
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / "framework_planes.png", dpi=120)
    print(f"wrote {out / 'framework_planes.png'}")


if __name__ == "__main__":
    main()
