//! `granflow dem chute CONFIG.toml --out DIR`: the thesis's inclined chute (Sec. 3.4, App. A.2,
//! A.3) run to a measured steady state, or until it stops or runs out of time.
//!
//! Writes (atomically): `DIR/summary.json` (`steady_state_found`, `outcome`, `depth_ratio`,
//! `slip_velocity_hat`, `surface_velocity_hat`, `mean_solid_fraction`, … each averaged value
//! with an `_err` twin, and `wall_seconds`), `DIR/profile.csv` (one row per layer: the
//! dimensionless `Z,v_s,u_hat,T_hat` of Eq. 6.22j with `_err` columns, so that it can be given
//! to `granflow incline --compare`, then the SI columns), `DIR/timeseries.csv` (one row per
//! record: mean velocity and kinetic energy against time, the steadiness evidence) and
//! `DIR/checkpoint.bin`. See docs/chute.md.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, bail};
use granflow_cells::chute::{ChuteCell, ChuteConfig, ChuteSummary, PROFILE_COLUMNS};
use granflow_cells::driver::Phase;

use crate::output::{CsvTable, Reuse, atomic_write, prepare_out_dir, write_json};
use crate::settings::{SetArgs, read_config};

/// Flags of `granflow dem chute`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The TOML config (see docs/chute.md; examples/dem/chute/).
    pub config: PathBuf,
    /// Output folder (created if needed).
    #[arg(long)]
    pub out: PathBuf,
    /// Continue from OUT/checkpoint.bin.
    #[arg(long)]
    pub resume: bool,
    /// Worker threads (0 = all cores); results do not depend on it.
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Steps between checkpoints (0 = only at the end).
    #[arg(long, default_value_t = 100_000)]
    pub checkpoint_every: u64,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// `--set KEY=VALUE` overrides of config keys (e.g. `--set flow.angle_deg=24`).
    #[command(flatten)]
    pub set: SetArgs,
    /// Replace the earlier chute run in the output folder (its files only).
    #[arg(long)]
    pub force: bool,
}

const OUTPUTS: &[&str] = &["summary.json", "profile.csv", "timeseries.csv", "checkpoint.bin"];

/// Runs `granflow dem chute`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let cfg: ChuteConfig = read_config(&args.config, &args.set.set)?;
    cfg.validate().with_context(|| format!("{}", args.config.display()))?;
    prepare_out_dir(&args.out, "dem chute", OUTPUTS, Reuse::from_flags(args.resume, args.force)?)?;
    let threads = args.threads;
    super::with_threads(threads, move || run_in_pool(&cfg, &args))?
}

fn save_checkpoint(out: &Path, cell: &ChuteCell, wall_seconds: f64) -> anyhow::Result<()> {
    atomic_write(&out.join("checkpoint.bin"), &cell.to_checkpoint(&wall_seconds.to_le_bytes())?)
}

fn run_in_pool(cfg: &ChuteConfig, args: &Args) -> anyhow::Result<()> {
    let out = &args.out;
    let ck = out.join("checkpoint.bin");
    let (mut cell, earlier) = if args.resume {
        let bytes = std::fs::read(&ck).with_context(|| format!("--resume: reading {}", ck.display()))?;
        let (cell, blob) =
            ChuteCell::from_checkpoint(&bytes).with_context(|| format!("--resume: {}", ck.display()))?;
        // The run-length keys may change on resume (to extend a run); nothing else.
        let mut same = cell.config().clone();
        same.measure.min_flow_time = cfg.measure.min_flow_time;
        same.measure.min_average_time = cfg.measure.min_average_time;
        same.measure.max_flow_time = cfg.measure.max_flow_time;
        if &same != cfg {
            bail!(
                "--resume: {} describes another experiment than {} (only measure.min_flow_time, \
                 measure.min_average_time and measure.max_flow_time may change on resume)",
                args.config.display(),
                ck.display()
            );
        }
        let mut cell = cell;
        cell.set_run_length(&cfg.measure).with_context(|| format!("--resume: {}", args.config.display()))?;
        let earlier = blob.get(..8).and_then(|b| b.try_into().ok()).map_or(0.0, f64::from_le_bytes);
        (cell, earlier)
    } else {
        let cell = ChuteCell::new(cfg.clone()).with_context(|| format!("{}", args.config.display()))?;
        super::warn_above_critical(
            cell.sim.time_step(),
            cell.sim.critical_time_step(),
            "procedure.time_step",
        );
        (cell, 0.0)
    };
    let bar = super::progress_bar(args.quiet, cell.progress().estimated_total_steps, 10);
    let t0 = Instant::now();
    let mut last = cell.progress().step;
    while !cell.is_finished() {
        cell.advance(2000)?;
        let p = cell.progress();
        bar.set_length(p.estimated_total_steps);
        bar.set_position(p.step);
        bar.set_prefix(p.phase.name());
        if p.phase == Phase::Flowing {
            let u = cell.records().last().map_or(0.0, |r| r.mean_velocity);
            bar.set_message(format!("flowing {:.3} s, ū = {u:.4} m/s", p.shear_time));
        }
        if args.checkpoint_every > 0 && p.step >= last + args.checkpoint_every {
            last = p.step;
            save_checkpoint(out, &cell, earlier + t0.elapsed().as_secs_f64())?;
            write_timeseries(out, &cell)?;
        }
    }
    bar.finish_and_clear();
    let wall = earlier + t0.elapsed().as_secs_f64();
    save_checkpoint(out, &cell, wall)?;
    write_timeseries(out, &cell)?;
    let s = cell.summary()?;
    write_profile(out, &s)?;
    let mut json = s.flat_json()?;
    if let Some(m) = json.as_object_mut() {
        m.insert("wall_seconds".into(), wall.into());
        m.insert("threads".into(), rayon::current_num_threads().into());
        m.insert("config".into(), args.config.display().to_string().into());
    }
    if let Some(bad) = first_non_finite(&json) {
        bail!("the summary has a non-finite `{bad}` (the averaging window is empty or the run blew up)");
    }
    write_json(&out.join("summary.json"), &json)?;
    match s.outcome {
        "steady" => println!(
            "steady after {:.2} s of flow: H/d = {:.2}, v_s = {:.3}, slip û = {:.3} ± {:.3}, surface û = {:.3} ± {:.3}; wrote {}",
            s.window_start_time,
            s.depth_ratio,
            s.mean_solid_fraction,
            s.slip_velocity_hat.value,
            s.slip_velocity_hat.std_err,
            s.surface_velocity_hat.value,
            s.surface_velocity_hat.std_err,
            out.display()
        ),
        other => eprintln!(
            "warning: no steady flow ({other}): mean velocity trend {:.4} m/s² over the last window; the profile \
             averages the last half of the flow (summary.json: steady_state_found = false)",
            s.velocity_trend
        ),
    }
    Ok(())
}

/// The first key whose value is null (a NaN or infinity serialised by serde_json).
fn first_non_finite(v: &serde_json::Value) -> Option<String> {
    v.as_object()?.iter().find(|(_, x)| x.is_null()).map(|(k, _)| k.clone())
}

fn write_profile(out: &Path, s: &ChuteSummary) -> anyhow::Result<()> {
    let mut t = CsvTable::new(PROFILE_COLUMNS)?;
    for row in s.profile_rows() {
        t.row(row.iter().map(|x| if x.is_finite() { format!("{x}") } else { String::new() }))?;
    }
    t.save(&out.join("profile.csv"))
}

fn write_timeseries(out: &Path, cell: &ChuteCell) -> anyhow::Result<()> {
    let mut t = CsvTable::new([
        "time",
        "flow_time",
        "phase",
        "mean_velocity",
        "kinetic_energy",
        "coordination_number",
    ])?;
    for r in cell.records() {
        t.row([
            format!("{}", r.time),
            format!("{}", r.flow_time),
            r.phase.name().to_string(),
            format!("{}", r.mean_velocity),
            format!("{}", r.kinetic_energy),
            format!("{}", r.coordination_number),
        ])?;
    }
    t.save(&out.join("timeseries.csv"))
}
