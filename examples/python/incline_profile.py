"""Steady inclined-flow profiles of thesis Table 6.5 (4 mm beads on a flat-frictional base,
θ = 23°; Fig. 6.9): solid fraction, velocity and granular temperature against height, for three
inclinations, drawn with matplotlib from granflow's Python package.

    pip install ./crates/granflow-py matplotlib
    python examples/python/incline_profile.py --out out/python    # writes incline_profile.png
"""

import argparse
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import granflow  # noqa: E402

HERE = pathlib.Path(__file__).resolve().parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/python", help="output folder")
    args = ap.parse_args()
    config = HERE.parent / "incline" / "table-6.5.toml"
    fig, axes = plt.subplots(1, 3, figsize=(12, 4.5), sharey=True)
    for angle in (23.0, 23.5, 24.0):
        r = granflow.incline(config, set={"geometry.angle_deg": angle})
        p = r.profile
        for ax, key in zip(axes, ("v_s", "u_hat", "T_hat")):
            ax.plot(p[key], p["Z"], marker=".", label=f"θ = {angle:g}°")
        print(f"θ = {angle:g}°: slip û = {r.summary['slip_velocity_hat']:.4f}, "
              f"surface û = {r.summary['surface_velocity_hat']:.4f}, R1 = {r.summary['residual_max']:.1e}")
    for ax, label in zip(axes, ("solid fraction v_s", "û = u/(gH sin θ)^½", "T̂ = T/(g d cos θ)")):
        ax.set_xlabel(label)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("Z = z/H")
    axes[0].legend()
    fig.suptitle("Table 6.5: stress-coefficient model, 4 mm beads, flat-frictional base")
    fig.tight_layout()
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    fig.savefig(out / "incline_profile.png", dpi=120)
    print(f"wrote {out / 'incline_profile.png'}")


if __name__ == "__main__":
    main()
