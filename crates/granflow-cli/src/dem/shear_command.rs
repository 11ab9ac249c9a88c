//! The skeleton `dem plane-shear` and `dem ring-shear` share: resuming a cell from its
//! checkpoint (only the run-length keys may change), driving it with checkpoints and a progress
//! bar, and writing the final checkpoint, summary.json, the time series and the cell's own
//! result files.

use std::path::Path;

use anyhow::{Context, bail};
use granflow_cells::driver::Experiment;
use granflow_dem::error::DemError;

use crate::output::{atomic_write, write_json};

/// What the shared skeleton needs from a shear cell beyond [`Experiment`].
pub(crate) trait ShearCommandCell: Experiment<Summary: serde::Serialize> + Sized {
    /// The cell's config.
    type Config: PartialEq;
    /// The cell's config with the run-length keys (`shear.min_shear_time`,
    /// `shear.min_average_time`, `shear.max_shear_time`) taken from `cfg`.
    fn config_with_run_length_of(&self, cfg: &Self::Config) -> Self::Config;
    /// Applies the run-length keys of `cfg`.
    fn set_run_length_of(&mut self, cfg: &Self::Config) -> Result<(), DemError>;
    /// Whether the summary found a steady state.
    fn steady(summary: &Self::Summary) -> bool;
    /// Writes `OUT/timeseries.csv`.
    fn write_timeseries(&self, out: &Path) -> anyhow::Result<()>;
    /// Writes the cell's profile tables.
    fn write_profiles(&self, out: &Path, summary: &Self::Summary) -> anyhow::Result<()>;
    /// Draws the cell's plots.
    fn plot(&self, out: &Path, summary: &Self::Summary) -> anyhow::Result<()>;
}

/// Implements [`ShearCommandCell`] for a cell type `$cell` with config `$cfg` (both with a
/// `shear` section holding the run-length keys, `set_run_length`, `summary.steady_state_found`),
/// calling the invoking module's `write_timeseries`, `write_profiles`, `plot_profiles` and
/// `plot_timeseries`.
macro_rules! shear_command_cell {
    ($cell:ty, $cfg:ty) => {
        impl $crate::dem::shear_command::ShearCommandCell for $cell {
            type Config = $cfg;
            fn config_with_run_length_of(&self, cfg: &$cfg) -> $cfg {
                let mut saved = self.config().clone();
                saved.shear.min_shear_time = cfg.shear.min_shear_time;
                saved.shear.min_average_time = cfg.shear.min_average_time;
                saved.shear.max_shear_time = cfg.shear.max_shear_time;
                saved
            }
            fn set_run_length_of(&mut self, cfg: &$cfg) -> Result<(), granflow_dem::error::DemError> {
                self.set_run_length(&cfg.shear)
            }
            fn steady(summary: &Summary) -> bool {
                summary.steady_state_found
            }
            fn write_timeseries(&self, out: &std::path::Path) -> anyhow::Result<()> {
                write_timeseries(out, self)
            }
            fn write_profiles(&self, out: &std::path::Path, summary: &Summary) -> anyhow::Result<()> {
                write_profiles(out, self, summary)
            }
            fn plot(&self, out: &std::path::Path, summary: &Summary) -> anyhow::Result<()> {
                plot_profiles(out, self, summary)?;
                plot_timeseries(out, self, summary)
            }
        }
    };
}
pub(crate) use shear_command_cell;

/// What the CLI keeps in the checkpoint besides the cell: wall seconds of earlier runs.
#[derive(Debug, Default, serde::Serialize, serde::Deserialize)]
pub(crate) struct RunClock {
    pub(crate) wall_seconds: f64,
}

/// The cell and clock of `OUT/checkpoint.bin`, refused if `cfg` (read from `config_path`)
/// describes another experiment than the checkpoint's.
pub(crate) fn resume<C: ShearCommandCell>(
    cfg: &C::Config,
    config_path: &Path,
    out: &Path,
) -> anyhow::Result<(C, RunClock)> {
    let ck_path = out.join("checkpoint.bin");
    let bytes =
        std::fs::read(&ck_path).with_context(|| format!("--resume: reading {}", ck_path.display()))?;
    let (mut cell, blob) =
        C::from_checkpoint(&bytes).with_context(|| format!("--resume: {}", ck_path.display()))?;
    let clock: RunClock = postcard::from_bytes(&blob).context("decoding the checkpoint's run data")?;
    if &cell.config_with_run_length_of(cfg) != cfg {
        bail!(
            "--resume: {} describes another experiment than {} (only shear.min_shear_time, shear.min_average_time and shear.max_shear_time may change)",
            config_path.display(),
            ck_path.display()
        );
    }
    cell.set_run_length_of(cfg)?;
    Ok((cell, clock))
}

/// Drives `cell` to its end (checkpoints every `checkpoint_every` steps), then writes the final
/// checkpoint, the time series, the profiles, summary.json (with `wall_seconds`,
/// `wall_seconds_this_run`, `threads`) and the plots; warns when no steady state was found.
pub(crate) fn finish<C: ShearCommandCell>(
    out: &Path,
    mut cell: C,
    clock: RunClock,
    quiet: bool,
    checkpoint_every: u64,
) -> anyhow::Result<()> {
    let this_run = super::drive_shear_cell(&mut cell, quiet, checkpoint_every, |cell, seconds| {
        save(out, cell, &RunClock { wall_seconds: clock.wall_seconds + seconds })?;
        cell.write_timeseries(out)
    })?;
    let total = RunClock { wall_seconds: clock.wall_seconds + this_run };
    save(out, &cell, &total)?;
    let summary = cell.summary()?;
    cell.write_timeseries(out)?;
    cell.write_profiles(out, &summary)?;
    let mut json = serde_json::to_value(&summary).context("summary")?;
    if let Some(m) = json.as_object_mut() {
        m.insert("wall_seconds".into(), total.wall_seconds.into());
        m.insert("wall_seconds_this_run".into(), this_run.into());
        m.insert("threads".into(), rayon::current_num_threads().into());
    }
    write_json(&out.join("summary.json"), &json)?;
    cell.plot(out, &summary)?;
    if !C::steady(&summary) {
        eprintln!(
            "warning: no steady state within shear.max_shear_time; the last half was averaged (summary.json: steady_state_found = false)"
        );
    }
    Ok(())
}

fn save<C: ShearCommandCell>(out: &Path, cell: &C, clock: &RunClock) -> anyhow::Result<()> {
    let blob = postcard::to_allocvec(clock).context("encoding run data")?;
    atomic_write(&out.join("checkpoint.bin"), &cell.to_checkpoint(&blob)?)
}

/// The time-series plots of a shear cell: its records (time, observables) averaged in groups so
/// that a panel has at most 400 points, and the start of the steady window drawn as a dashed
/// line.
pub(crate) struct TimeseriesPlot<'a, O> {
    records: Vec<(f64, &'a O)>,
    group: usize,
    steady_time: f64,
}

impl<'a, O> TimeseriesPlot<'a, O> {
    /// The records (time, observables) and the start of the steady window, s.
    pub(crate) fn new(records: impl Iterator<Item = (f64, &'a O)>, steady_time: f64) -> Self {
        let records: Vec<_> = records.collect();
        let group = records.len().div_ceil(400).max(1);
        Self { records, group, steady_time }
    }

    /// Records per plotted point.
    pub(crate) fn group(&self) -> usize {
        self.group
    }

    /// The group means of `f` against the group means of the time.
    pub(crate) fn series(&self, label: &str, f: fn(&O) -> f64) -> granflow_plot::Series {
        let pts = self
            .records
            .chunks(self.group)
            .map(|c| {
                let n = c.len() as f64;
                (c.iter().map(|r| r.0).sum::<f64>() / n, c.iter().map(|r| f(r.1)).sum::<f64>() / n)
            })
            .collect();
        granflow_plot::Series::line(label, pts)
    }

    /// `panel` with the start of the steady window as a dashed vertical line over its range.
    pub(crate) fn mark(&self, panel: granflow_plot::Panel) -> granflow_plot::Panel {
        let (lo, hi) = panel
            .series
            .iter()
            .flat_map(|x| x.points.iter().map(|p| p.1))
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
        let t = self.steady_time;
        panel.with_series(
            granflow_plot::Series::line("steady window", vec![(t, lo), (t, hi)])
                .with_marker(granflow_plot::Marker::Dashed)
                .with_color(7),
        )
    }
}
