//! `granflow dem ring-shear CONFIG.toml --out DIR`: the thesis's ring shear cell (Sec. 3.3,
//! App. A.4) — or, with `cell.inner_radius = 0`, the cylindrical shear cell of Sec. 5.3.1 — run
//! to a measured steady state.
//!
//! Writes (every file atomically): `DIR/summary.json` (the steady-state values, each with an
//! `_err` twin, plus `tau_xz_bottom`, `steady_state_found`, `wall_seconds`, …),
//! `DIR/timeseries.csv` (one row per record), `DIR/profiles.csv` (vertical profile),
//! `DIR/profiles_radial.csv` (radial profile with the local shear rate), `DIR/profiles_rz.csv`
//! (the r × z grid), `DIR/profiles.png|svg`, `DIR/timeseries.png|svg`, and `DIR/checkpoint.bin`
//! every `--checkpoint-every` steps and at the end. `--resume` continues from the checkpoint
//! bit-identically; only the run-length keys (`shear.min_shear_time`, `shear.min_average_time`,
//! `shear.max_shear_time`) may change. See docs/ring-shear.md.

use std::path::{Path, PathBuf};

use anyhow::Context;
use granflow_cells::ring_shear::{Observables, Phase, RingShearCell, RingShearConfig, Summary};
use granflow_plot::{Figure, Legend, Marker, Panel, Series};

use super::shear_command::{self, RunClock};
use crate::output::{CsvTable, Reuse, prepare_out_dir};
use crate::settings::{SetArgs, read_config};

/// Flags of `granflow dem ring-shear`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The TOML config (see docs/ring-shear.md; examples/dem/ring-shear/table-3.3-1.toml).
    pub config: PathBuf,
    /// Output folder (created if needed).
    #[arg(long)]
    pub out: PathBuf,
    /// Continue from OUT/checkpoint.bin.
    #[arg(long)]
    pub resume: bool,
    /// Worker threads (0 = all cores). Results do not depend on it.
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Steps between checkpoints (0 = only at the end).
    #[arg(long, default_value_t = 50_000)]
    pub checkpoint_every: u64,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// `--set KEY=VALUE` overrides of config keys (e.g. `--set shear.angular_velocity=200`,
    /// `--set control.sigma_z=1.5e5`).
    #[command(flatten)]
    pub set: SetArgs,
    /// Replace the earlier ring-shear run in the output folder (its files only).
    #[arg(long)]
    pub force: bool,
    /// Accept an explicit `procedure.time_step` above the critical one (with a warning naming
    /// the ratio); the same as `--set procedure.allow_large_time_step=true`.
    #[arg(long)]
    pub allow_large_time_step: bool,
}

/// Runs `granflow dem ring-shear`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut cfg: RingShearConfig = read_config(&args.config, &args.set.set)?;
    cfg.procedure.allow_large_time_step |= args.allow_large_time_step;
    cfg.validate().with_context(|| format!("{}", args.config.display()))?;
    prepare_out_dir(
        &args.out,
        "dem ring-shear",
        &[
            "summary.json",
            "timeseries.csv",
            "profiles.csv",
            "profiles_radial.csv",
            "profiles_rz.csv",
            "checkpoint.bin",
            "*.png",
            "*.svg",
        ],
        Reuse::from_flags(args.resume, args.force)?,
    )?;
    let threads = args.threads;
    super::with_threads(threads, move || run_in_pool(&cfg, &args))?
}

fn run_in_pool(cfg: &RingShearConfig, args: &Args) -> anyhow::Result<()> {
    let out = &args.out;
    let (cell, clock) = if args.resume {
        shear_command::resume::<RingShearCell>(cfg, &args.config, out)?
    } else {
        let cell = RingShearCell::new(cfg.clone())?;
        super::warn_above_critical(
            cell.sim.time_step(),
            cell.full_size_critical_time_step(),
            "procedure.time_step",
        );
        (cell, RunClock::default())
    };
    shear_command::finish(out, cell, clock, args.quiet, args.checkpoint_every)
}

shear_command::shear_command_cell!(RingShearCell, RingShearConfig);

fn write_timeseries(out: &Path, cell: &RingShearCell) -> anyhow::Result<()> {
    let mut head: Vec<&str> = vec!["time", "shear_time", "phase", "angular_velocity"];
    head.extend_from_slice(Observables::NAMES);
    let mut t = CsvTable::new(head)?;
    for r in cell.records() {
        let mut row = vec![format!("{}", r.time), format!("{}", r.shear_time), r.phase.name().to_string()];
        row.push(format!("{}", r.angular_velocity));
        row.extend(r.obs.values().iter().map(|v| format!("{v}")));
        t.row(row)?;
    }
    t.save(&out.join("timeseries.csv"))
}

fn write_profiles(out: &Path, cell: &RingShearCell, s: &Summary) -> anyhow::Result<()> {
    let central = cell.central_layers();
    let mut t = CsvTable::new([
        "layer",
        "z",
        "z_over_d",
        "solid_fraction",
        "angular_velocity",
        "velocity_at_mean_radius",
        "mean_azimuthal_velocity",
        "granular_temperature",
        "coordination_number",
        "sliding_fraction",
        "central",
    ])?;
    for (l, p) in cell.vertical_profile().iter().enumerate() {
        t.row([
            format!("{l}"),
            format!("{}", p.z),
            format!("{}", p.z / s.diameter),
            format!("{}", p.solid_fraction),
            format!("{}", p.angular_velocity),
            format!("{}", p.velocity_at_mean_radius),
            format!("{}", p.mean_azimuthal_velocity),
            format!("{}", p.granular_temperature),
            format!("{}", p.coordination_number),
            format!("{}", p.sliding_fraction),
            format!("{}", u8::from(central.contains(&l))),
        ])?;
    }
    t.save(&out.join("profiles.csv"))?;
    let mut t = CsvTable::new([
        "bin",
        "r",
        "r_inner",
        "r_outer",
        "r_over_d",
        "solid_fraction",
        "mean_azimuthal_velocity",
        "angular_velocity",
        "granular_temperature",
        "coordination_number",
        "sliding_fraction",
        "shear_rate",
        "shear_rate_eq_3_10",
    ])?;
    for (b, p) in cell.radial_profile().iter().enumerate() {
        t.row([
            format!("{b}"),
            format!("{}", p.r),
            format!("{}", p.r_inner),
            format!("{}", p.r_outer),
            format!("{}", p.r / s.diameter),
            format!("{}", p.solid_fraction),
            format!("{}", p.mean_azimuthal_velocity),
            format!("{}", p.angular_velocity),
            format!("{}", p.granular_temperature),
            format!("{}", p.coordination_number),
            format!("{}", p.sliding_fraction),
            format!("{}", p.shear_rate),
            format!("{}", p.shear_rate_eq_3_10),
        ])?;
    }
    t.save(&out.join("profiles_radial.csv"))?;
    let cells = cell.window_grid();
    let vs = cell.grid_solid_fraction(&cells);
    let mut t = CsvTable::new([
        "r",
        "z",
        "solid_fraction",
        "mean_azimuthal_velocity",
        "angular_velocity",
        "granular_temperature",
        "coordination_number",
    ])?;
    for (((r, z), c), v) in cell.grid_centres().into_iter().zip(&cells).zip(&vs) {
        t.row([
            format!("{r}"),
            format!("{z}"),
            format!("{v}"),
            format!("{}", c.mu / c.mass),
            format!("{}", c.angular_velocity()),
            format!("{}", c.granular_temperature()),
            format!("{}", c.coordination_number()),
        ])?;
    }
    t.save(&out.join("profiles_rz.csv"))
}

/// Vertical profiles (solid fraction, Ω R, granular temperature against z/d) and the radial
/// profile (ū_θ and the local shear rate against r/d, with Eq. 3.10 at each radius).
fn plot_profiles(out: &Path, cell: &RingShearCell, s: &Summary) -> anyhow::Result<()> {
    let d = s.diameter;
    let vp = cell.vertical_profile();
    let rp = cell.radial_profile();
    let pts = |f: &dyn Fn(&granflow_cells::ring_shear::VerticalProfile) -> f64| -> Vec<(f64, f64)> {
        vp.iter().map(|p| (f(p), p.z / d)).collect()
    };
    let title = format!(
        "σz = {:.4} kPa, e = {:.4}, γ̇ = {:.4} 1/s",
        s.sigma_z.value / 1e3,
        s.void_ratio.value,
        s.shear_rate.value
    );
    let vs = Panel::new(title, "solid fraction v_s", "z/d").with_series(
        Series::points("layers (Eq. 3.11)", pts(&|p| p.solid_fraction)).with_marker(Marker::LinePoints),
    );
    let top = (s.effective_height.value + 0.5 * d) / d;
    let u = Panel::new("azimuthal velocity at R", "Ω R (m/s)", "z/d")
        .with_series(
            Series::points("layers", pts(&|p| p.velocity_at_mean_radius)).with_marker(Marker::LinePoints),
        )
        .with_series(Series::points(
            "plates",
            vec![(s.angular_velocity.abs() * s.mean_radius, 0.5), (0.0, top)],
        ))
        .with_legend(Legend::UpperRight);
    let t = Panel::new("granular temperature", "T (m²/s²)", "z/d").with_series(
        Series::points("layers", pts(&|p| p.granular_temperature)).with_marker(Marker::LinePoints),
    );
    let rr: Vec<(f64, f64)> = rp.iter().map(|p| (p.r / d, p.mean_azimuthal_velocity)).collect();
    let r_u = Panel::new("radial profile (central layers)", "r/d", "ū_θ (m/s)")
        .with_series(Series::points("ū_θ", rr).with_marker(Marker::LinePoints));
    let r_g = Panel::new("local shear rate", "r/d", "γ̇ (1/s)")
        .with_series(
            Series::points("−r dΩ/dz", rp.iter().map(|p| (p.r / d, p.shear_rate)).collect())
                .with_marker(Marker::LinePoints),
        )
        .with_series(
            Series::line(
                "ω r / H_d (Eq. 3.10)",
                rp.iter().map(|p| (p.r / d, p.shear_rate_eq_3_10)).collect(),
            )
            .with_marker(Marker::Dashed),
        )
        .with_legend(Legend::UpperLeft);
    let r_v = Panel::new("radial solid fraction", "r/d", "v_s").with_series(
        Series::points("bins", rp.iter().map(|p| (p.r / d, p.solid_fraction)).collect())
            .with_marker(Marker::LinePoints),
    );
    Figure::new(vec![vs, u, t, r_u, r_g, r_v], 3)
        .save(&out.join("profiles.png"), &out.join("profiles.svg"))?;
    Ok(())
}

/// Time series with the start of the averaging window marked (records averaged in groups so
/// that at most 400 points a series are drawn).
fn plot_timeseries(out: &Path, cell: &RingShearCell, s: &Summary) -> anyhow::Result<()> {
    let plot = shear_command::TimeseriesPlot::new(
        cell.records().iter().filter(|r| r.phase != Phase::Growth).map(|r| (r.shear_time, &r.obs)),
        s.steady_state_time,
    );
    let (series, mark) = (|l: &str, f: fn(&Observables) -> f64| plot.series(l, f), |p: Panel| plot.mark(p));
    let group = plot.group();
    let x = format!("time since the start of the ramp (s); means of {group} records");
    let x = x.as_str();
    let e = mark(
        Panel::new("void ratio (H_d)", x, "e")
            .with_series(series("e", |o| o.void_ratio))
            .with_legend(Legend::UpperRight),
    );
    let sz = mark(
        Panel::new(format!("vertical stress (applied {} Pa)", s.sigma_z_applied), x, "σz (Pa)")
            .with_series(series("top plate (servo)", |o| o.sigma_z))
            .with_series(series("bottom plate", |o| o.sigma_z_bottom))
            .with_legend(Legend::UpperRight),
    );
    let tau = mark(
        Panel::new("shear stress (Eq. 3.9)", x, "τ (Pa)")
            .with_series(series("top plate", |o| o.tau_xz))
            .with_series(series("bottom plate", |o| o.tau_xz_bottom))
            .with_legend(Legend::UpperRight),
    );
    let rate = mark(
        Panel::new("shear", x, "1/s, rad/s")
            .with_series(series("γ̇ (Eq. 3.10, 1/s)", |o| o.shear_rate))
            .with_series(series("mean angular velocity (rad/s)", |o| o.flow_angular_velocity))
            .with_legend(Legend::LowerRight),
    );
    Figure::new(vec![e, sz, tau, rate], 2).save(&out.join("timeseries.png"), &out.join("timeseries.svg"))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use granflow_cells::ring_shear::SUMMARY_KEYS;

    /// A tiny, fast cell (the library test's: 2 rings, 250 spheres, short phases).
    fn cfg(min_shear: f64) -> String {
        format!(
            r#"
[cell]
diameter = 0.005
inner_radius = 0.01
outer_radius = 0.02
height = 0.042
particles = 250

[control]
sigma_z = 2e4
servo_coefficient = 8.0

[shear]
angular_velocity = 40.0
increments = 2
increment_steps = 150
min_shear_time = {min_shear}
min_average_time = 0.001
max_shear_time = {min_shear}

[procedure]
growth_stages = 5
growth_steps = 60
consolidation_steps = 1200

[measure]
sample_every = 5
record_samples = 4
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
            checkpoint_every: 1000,
            quiet: true,
            set: SetArgs::default(),
            force: false,
            allow_large_time_step: false,
        })
    }

    #[test]
    fn writes_every_output_and_an_extended_resume_equals_one_run() {
        let a = tempfile::tempdir().expect("tempdir");
        run_cfg(a.path(), &cfg(0.003), false).expect("run");
        let out = a.path().join("out");
        for f in [
            "summary.json",
            "timeseries.csv",
            "profiles.csv",
            "profiles_radial.csv",
            "profiles_rz.csv",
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
        for k in ["steady_state_time", "simulated_time", "wall_seconds", "steady_state_found"] {
            assert!(!s[k].is_null(), "{k}");
        }
        // Run to 0.0015 s, then resumed to 0.003 s: the same records as one run.
        let b = tempfile::tempdir().expect("tempdir");
        run_cfg(b.path(), &cfg(0.0015), false).expect("short run");
        run_cfg(b.path(), &cfg(0.003), true).expect("resume");
        let x = std::fs::read(out.join("timeseries.csv")).expect("a");
        let y = std::fs::read(b.path().join("out/timeseries.csv")).expect("b");
        assert!(x == y, "timeseries.csv differs after resume");
        let e = run_cfg(b.path(), &cfg(0.003).replace("2e4", "3e4"), true).expect_err("other physics");
        assert!(format!("{e:#}").contains("another experiment"), "{e:#}");
    }

    #[test]
    fn unknown_keys_and_bad_values_are_named() {
        let d = tempfile::tempdir().expect("tempdir");
        let p = d.path().join("c.toml");
        std::fs::write(&p, cfg(0.004).replace("sigma_z = 2e4", "sigma_z = 2e4\nsigmaz = 1.0"))
            .expect("write");
        let e = read_config::<RingShearConfig>(&p, &[]).expect_err("unknown key");
        assert!(format!("{e}").contains("sigmaz"), "{e}");
        let e = run_cfg(
            d.path(),
            &cfg(0.004).replace("angular_velocity = 40.0", "angular_velocity = 0.0"),
            false,
        )
        .expect_err("zero velocity");
        assert!(format!("{e:#}").contains("shear.angular_velocity"), "{e:#}");
    }

    /// The shipped ring-shear configs parse, validate and build their cell.
    #[test]
    fn shipped_configs_build() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/dem/ring-shear");
        let mut n = 0;
        let mut names: Vec<String> = (1..=13).map(|k| format!("table-3.3-{k}")).collect();
        names.extend((1..=4).map(|k| format!("table-3.4-{k}")));
        names.push("cylindrical-spheres".into());
        for name in names {
            let p = dir.join(format!("{name}.toml"));
            let c: RingShearConfig = read_config(&p, &[]).unwrap_or_else(|e| panic!("{e:#}"));
            c.validate().unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            n += 1;
        }
        assert_eq!(n, 18);
    }
}
