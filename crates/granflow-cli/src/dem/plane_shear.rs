//! `granflow dem plane-shear CONFIG.toml --out DIR`: the thesis's plane-shear cell (Sec. 3.2,
//! App. A.1, A.3) run to a measured steady state.
//!
//! Writes (every file atomically): `DIR/summary.json` (the steady-state values, each with an
//! `_err` twin, plus `steady_state_time`, `simulated_time`, `wall_seconds`),
//! `DIR/timeseries.csv` (one row per record), `DIR/profiles.csv` (layer profiles of the
//! averaging window), `DIR/profiles.png|svg` (as thesis Fig. 3.2), `DIR/timeseries.png|svg`,
//! and `DIR/checkpoint.bin` every `--checkpoint-every` steps and at the end. `--resume`
//! continues from the checkpoint bit-identically; the physics comes from the checkpoint and
//! must match the config, whose run-length keys (`shear.min_shear_time`,
//! `shear.min_average_time`, `shear.max_shear_time`) may be changed to extend a run. See
//! docs/plane-shear.md.

use std::path::{Path, PathBuf};

use anyhow::Context;
use granflow_cells::plane_shear::{Observables, Phase, PlaneShearCell, PlaneShearConfig, Summary};
use granflow_plot::{Figure, Legend, Marker, Panel, Series};

use super::shear_command::{self, RunClock};
use crate::output::{CsvTable, Reuse, prepare_out_dir};
use crate::settings::{SetArgs, read_config};

/// Flags of `granflow dem plane-shear`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The TOML config (see docs/plane-shear.md; examples/dem/table-3.2-C.toml).
    pub config: PathBuf,
    /// Output folder (created if needed).
    #[arg(long)]
    pub out: PathBuf,
    /// Continue from OUT/checkpoint.bin.
    #[arg(long)]
    pub resume: bool,
    /// Worker threads (0 = all cores). Results do not depend on it; the 912-sphere cell runs
    /// fastest on one.
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Steps between checkpoints (0 = only at the end).
    #[arg(long, default_value_t = 50_000)]
    pub checkpoint_every: u64,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// `--set KEY=VALUE` overrides of config keys (e.g. `--set shear.bottom_velocity=5`,
    /// `--set control.sigma_z=2e5`).
    #[command(flatten)]
    pub set: SetArgs,
    /// Replace the earlier plane-shear run in the output folder (its files only).
    #[arg(long)]
    pub force: bool,
    /// Accept an explicit `procedure.time_step` above the critical one (with a warning naming
    /// the ratio); the same as `--set procedure.allow_large_time_step=true`.
    #[arg(long)]
    pub allow_large_time_step: bool,
}

/// Runs `granflow dem plane-shear`.
pub fn run(args: Args) -> anyhow::Result<()> {
    run_from(args, None)
}

/// Runs `granflow dem plane-shear`, starting from `start` (a cell continued from another
/// point's final state, [`PlaneShearCell::continue_with`]) instead of a new packing, unless
/// `--resume` continues this run's own checkpoint.
pub fn run_from(args: Args, start: Option<PlaneShearCell>) -> anyhow::Result<()> {
    let mut cfg: PlaneShearConfig = read_config(&args.config, &args.set.set)?;
    cfg.procedure.allow_large_time_step |= args.allow_large_time_step;
    cfg.validate().with_context(|| format!("{}", args.config.display()))?;
    prepare_out_dir(
        &args.out,
        "dem plane-shear",
        &["summary.json", "timeseries.csv", "profiles.csv", "checkpoint.bin", "*.png", "*.svg"],
        Reuse::from_flags(args.resume, args.force)?,
    )?;
    let threads = args.threads;
    super::with_threads(threads, move || run_in_pool(&cfg, &args, start))?
}

fn run_in_pool(cfg: &PlaneShearConfig, args: &Args, start: Option<PlaneShearCell>) -> anyhow::Result<()> {
    let out = &args.out;
    let (cell, clock) = if args.resume {
        shear_command::resume::<PlaneShearCell>(cfg, &args.config, out)?
    } else if let Some(cell) = start {
        (cell, RunClock::default())
    } else {
        let cell = PlaneShearCell::new(cfg.clone())?;
        super::warn_above_critical(
            cell.sim.time_step(),
            cell.full_size_critical_time_step(),
            "procedure.time_step",
        );
        (cell, RunClock::default())
    };
    shear_command::finish(out, cell, clock, args.quiet, args.checkpoint_every)
}

shear_command::shear_command_cell!(PlaneShearCell, PlaneShearConfig);

fn write_timeseries(out: &Path, cell: &PlaneShearCell) -> anyhow::Result<()> {
    let mut head: Vec<&str> = vec!["time", "shear_time", "phase", "bottom_velocity"];
    head.extend_from_slice(Observables::NAMES);
    let mut t = CsvTable::new(head)?;
    for r in cell.records() {
        let mut row = vec![format!("{}", r.time), format!("{}", r.shear_time), r.phase.name().to_string()];
        row.push(format!("{}", r.bottom_velocity));
        row.extend(r.obs.values().iter().map(|v| format!("{v}")));
        t.row(row)?;
    }
    t.save(&out.join("timeseries.csv"))
}

fn write_profiles(out: &Path, cell: &PlaneShearCell, s: &Summary) -> anyhow::Result<()> {
    let mut t = CsvTable::new([
        "layer",
        "z",
        "z_over_d",
        "solid_fraction",
        "mean_velocity_x",
        "fluctuation_x",
        "fluctuation_y",
        "fluctuation_z",
        "velocity_correlation_xz",
        "central",
    ])?;
    let central = cell.central_layers();
    for (l, p) in cell.profiles().iter().enumerate() {
        t.row([
            format!("{l}"),
            format!("{}", p.z),
            format!("{}", p.z / s.diameter),
            format!("{}", p.solid_fraction),
            format!("{}", p.mean_velocity_x),
            format!("{}", p.fluctuation_x),
            format!("{}", p.fluctuation_y),
            format!("{}", p.fluctuation_z),
            format!("{}", p.velocity_correlation_xz),
            format!("{}", u8::from(central.contains(&l))),
        ])?;
    }
    t.save(&out.join("profiles.csv"))
}

/// Profiles as thesis Fig. 3.2: solid fraction, mean velocity and fluctuation velocities
/// against height (in mean diameters), with the fitted line of the central layers.
fn plot_profiles(out: &Path, cell: &PlaneShearCell, s: &Summary) -> anyhow::Result<()> {
    let d = s.diameter;
    let prof = cell.profiles();
    let central = cell.central_layers();
    let pts = |f: &dyn Fn(&granflow_cells::measure::LayerProfile) -> f64| -> Vec<(f64, f64)> {
        prof.iter().map(|p| (f(p), p.z / d)).collect()
    };
    let zc: Vec<f64> = central.clone().map(|l| prof[l].z).collect();
    let uc: Vec<f64> = central.clone().map(|l| prof[l].mean_velocity_x).collect();
    let (b, a) = granflow_cells::measure::linear_fit(&zc, &uc);
    let (z0, z1) = (zc[0], zc[zc.len() - 1]);
    let fit = vec![(a + b * z0, z0 / d), (a + b * z1, z1 / d)];
    let top_h = cell.records().last().map_or(f64::NAN, |r| r.obs.top_height);
    let walls = vec![(s.bottom_velocity, 0.5), (0.0, (top_h - 0.5 * d) / d)];
    let title = format!(
        "σz = {:.4} kPa, e = {:.4}, γ̇d = {:.4} m/s",
        s.sigma_z.value / 1e3,
        s.void_ratio.value,
        s.shear_velocity.value
    );
    let vs = room_for_legend(Panel::new(title, "solid fraction v_s", "z/d").with_series(
        Series::points("layers (Eq. 3.11)", pts(&|p| p.solid_fraction)).with_marker(Marker::LinePoints),
    ));
    let u = Panel::new("mean velocity (Eq. 3.6a)", "ū_x (m/s)", "z/d")
        .with_series(Series::points("layers", pts(&|p| p.mean_velocity_x)).with_marker(Marker::LinePoints))
        .with_series(
            Series::line(format!("fit, γ̇ = {:.3} 1/s", s.shear_rate.value), fit).with_marker(Marker::Dashed),
        )
        .with_series(Series::points("boundary layers", walls))
        .with_legend(Legend::UpperRight);
    let f = room_for_legend(
        Panel::new("fluctuation velocities (Eq. 3.6b–d)", "√⟨u′²⟩ (m/s)", "z/d")
            .with_series(Series::points("x", pts(&|p| p.fluctuation_x)).with_marker(Marker::LinePoints))
            .with_series(Series::points("y", pts(&|p| p.fluctuation_y)).with_marker(Marker::LinePoints))
            .with_series(Series::points("z", pts(&|p| p.fluctuation_z)).with_marker(Marker::LinePoints)),
    );
    Figure::new(vec![vs, u, f], 3).save(&out.join("profiles.png"), &out.join("profiles.svg"))?;
    Ok(())
}

/// Widens the x range to the right so that the legend (upper right) covers no point.
fn room_for_legend(mut panel: Panel) -> Panel {
    let (lo, hi) = panel
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.0))
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if lo < hi {
        let span = hi - lo;
        panel.x_range = Some((lo - 0.05 * span, hi + 0.45 * span));
    }
    panel.with_legend(Legend::UpperRight)
}

/// Time series with the start of the averaging window marked. Records are averaged in
/// consecutive groups (at most 400 points a series) so that the collisional stress noise of
/// single records does not hide the trends.
fn plot_timeseries(out: &Path, cell: &PlaneShearCell, s: &Summary) -> anyhow::Result<()> {
    let plot = shear_command::TimeseriesPlot::new(
        cell.records().iter().filter(|r| r.phase != Phase::Growth).map(|r| (r.shear_time, &r.obs)),
        s.steady_state_time,
    );
    let (series, mark) = (|l: &str, f: fn(&Observables) -> f64| plot.series(l, f), |p: Panel| plot.mark(p));
    let group = plot.group();
    let x = format!("time since the start of shearing (s); means of {group} records");
    let x = x.as_str();
    let e = mark(
        Panel::new("void ratio", x, "e")
            .with_series(series("region", |o| o.void_ratio))
            .with_series(series("cell (App. A.1 Void_R)", |o| o.void_ratio_cell))
            .with_series(series("measurement sphere", |o| o.void_ratio_sphere))
            .with_legend(Legend::LowerRight),
    );
    let sz = mark(
        Panel::new(format!("vertical stress (applied {} Pa)", s.sigma_z_applied), x, "σz (Pa)")
            .with_series(series("region (contact + kinetic)", |o| o.sigma_z))
            .with_series(series("top layer", |o| o.sigma_z_wall))
            .with_series(series("bottom layer", |o| o.sigma_z_bottom))
            .with_legend(Legend::UpperRight),
    );
    let tau = mark(
        Panel::new("shear stress", x, "τxz (Pa)")
            .with_series(series("region", |o| o.tau_xz))
            .with_series(series("bottom layer", |o| o.tau_xz_wall))
            .with_legend(Legend::UpperRight),
    );
    let rate = mark(
        Panel::new("shear", x, "1/s, m/s")
            .with_series(series("γ̇ of the region (1/s)", |o| o.shear_rate_region))
            .with_series(series("mean flow velocity (m/s)", |o| o.flow_velocity))
            .with_legend(Legend::LowerRight),
    );
    Figure::new(vec![e, sz, tau, rate], 2).save(&out.join("timeseries.png"), &out.join("timeseries.svg"))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use granflow_cells::plane_shear::SUMMARY_KEYS;

    /// A tiny, fast cell (5d × 5d, 231 spheres, short set-up and shearing).
    fn cfg(min_shear: f64) -> String {
        format!(
            r#"
[cell]
diameter = 0.04
cells_x = 5
cells_y = 5
particles = 231

[control]
sigma_z = 984.0

[shear]
bottom_velocity = 6.0
increments = 2
increment_steps = 500
min_shear_time = {min_shear}
min_average_time = 0.01
max_shear_time = {min_shear}

[procedure]
growth_stages = 10
growth_steps = 100
consolidation_steps = 1000
"#
        )
    }

    fn run_cfg(dir: &Path, text: &str, resume: bool) -> anyhow::Result<()> {
        let path = dir.join("c.toml");
        std::fs::write(&path, text).expect("write config");
        run(Args {
            config: path,
            out: dir.join("out"),
            resume,
            threads: 1,
            checkpoint_every: 3000,
            quiet: true,
            set: SetArgs::default(),
            force: false,
            allow_large_time_step: false,
        })
    }

    #[test]
    fn writes_every_output_and_an_extended_resume_equals_one_run() {
        let a = tempfile::tempdir().expect("tempdir");
        run_cfg(a.path(), &cfg(0.04), false).expect("run");
        let out = a.path().join("out");
        for f in [
            "summary.json",
            "timeseries.csv",
            "profiles.csv",
            "profiles.png",
            "profiles.svg",
            "timeseries.png",
            "timeseries.svg",
            "checkpoint.bin",
        ] {
            assert!(out.join(f).exists(), "{f} missing");
        }
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).expect("read"))
                .expect("json");
        for k in SUMMARY_KEYS {
            assert!(s[k].is_number() && s[format!("{k}_err")].is_number(), "{k}");
        }
        for k in ["steady_state_time", "simulated_time", "wall_seconds"] {
            assert!(s[k].is_number(), "{k}");
        }
        // The same experiment run to 0.02 s, then resumed with a longer shearing time, gives
        // the same records as one run to 0.04 s.
        let b = tempfile::tempdir().expect("tempdir");
        run_cfg(b.path(), &cfg(0.02), false).expect("short run");
        run_cfg(b.path(), &cfg(0.04), true).expect("resume");
        let x = std::fs::read(out.join("timeseries.csv")).expect("a");
        let y = std::fs::read(b.path().join("out/timeseries.csv")).expect("b");
        assert!(x == y, "timeseries.csv differs after resume");
        // A resumed run must describe the same experiment.
        let e = run_cfg(b.path(), &cfg(0.04).replace("984.0", "985.0"), true).expect_err("other physics");
        assert!(format!("{e:#}").contains("another experiment"), "{e:#}");
    }

    #[test]
    fn unknown_keys_and_bad_values_are_named() {
        let d = tempfile::tempdir().expect("tempdir");
        let p = d.path().join("c.toml");
        std::fs::write(&p, cfg(0.04).replace("sigma_z = 984.0", "sigma_z = 984.0\nsigmaz = 1.0"))
            .expect("write");
        let e = read_config::<PlaneShearConfig>(&p, &[]).expect_err("unknown key");
        assert!(format!("{e}").contains("sigmaz"), "{e}");
        let e =
            run_cfg(d.path(), &cfg(0.04).replace("bottom_velocity = 6.0", "bottom_velocity = 0.0"), false)
                .expect_err("zero velocity");
        assert!(format!("{e:#}").contains("shear.bottom_velocity"), "{e:#}");
    }

    /// The shipped plane-shear configs parse, validate and build their cell.
    #[test]
    fn shipped_configs_build() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/dem");
        let mut n = 0;
        for name in ["table-3.2-B", "table-3.2-C", "table-4.1-E", "table-4.1-F", "quasi-static"] {
            let p = dir.join(format!("{name}.toml"));
            let c: PlaneShearConfig = read_config(&p, &[]).unwrap_or_else(|e| panic!("{e:#}"));
            PlaneShearCell::new(c).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            n += 1;
        }
        assert_eq!(n, 5);
    }
}
