//! `granflow dem …`: discrete element simulations.

mod bench;
pub mod chute;
mod machine;
pub mod plane_shear;
pub mod ring_shear;
mod run;
mod shear_command;

/// DEM subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum DemCommand {
    /// Run a DEM box from a TOML config.
    Run(run::Args),
    /// Benchmark the engine on a named problem; prints one JSON line.
    Bench(bench::Args),
    /// The thesis's plane-shear cell (Sec. 3.2) to steady state.
    PlaneShear(plane_shear::Args),
    /// The thesis's inclined chute (Sec. 3.4) to a steady flow.
    Chute(chute::Args),
    /// The thesis's ring shear cell (Sec. 3.3) or cylindrical shear cell (Sec. 5.3.1) to steady state.
    RingShear(ring_shear::Args),
}

/// Dispatches a DEM subcommand.
pub fn run(cmd: DemCommand) -> anyhow::Result<()> {
    match cmd {
        DemCommand::Run(a) => run::run(a),
        DemCommand::Bench(a) => bench::run(a),
        DemCommand::PlaneShear(a) => plane_shear::run(a),
        DemCommand::Chute(a) => chute::run(a),
        DemCommand::RingShear(a) => ring_shear::run(a),
    }
}

/// Reads a LAMMPS data file (`.gz` files are decompressed on the fly).
pub fn read_data_file(path: &std::path::Path) -> anyhow::Result<granflow_dem::io::lammps_data::DataFile> {
    use anyhow::Context;
    let f = std::fs::File::open(path).with_context(|| format!("opening data file {}", path.display()))?;
    let data = if path.extension().is_some_and(|e| e == "gz") {
        granflow_dem::io::lammps_data::read(std::io::BufReader::new(flate2::read::GzDecoder::new(f)))
    } else {
        granflow_dem::io::lammps_data::read(std::io::BufReader::new(f))
    };
    data.with_context(|| format!("reading data file {}", path.display()))
}

/// The progress bar of a cell's command (hidden with `quiet`): phase, steps, a message,
/// elapsed time and ETA; `prefix_width` fits the longest phase name.
pub fn progress_bar(quiet: bool, total_steps: u64, prefix_width: usize) -> indicatif::ProgressBar {
    if quiet {
        return indicatif::ProgressBar::hidden();
    }
    let b = indicatif::ProgressBar::new(total_steps);
    b.set_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{{prefix:>{prefix_width}}} {{bar:30}} {{pos}}/{{len}} steps  {{msg}}  elapsed {{elapsed}}  ETA {{eta}}"
        ))
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    b
}

/// Drives a shear cell (plane or ring shear) to its end through `granflow_cells::driver::run`
/// with a progress bar (hidden with `quiet`), calling `checkpoint(cell, seconds of this run)`
/// every `checkpoint_every` steps (0 = never); returns the seconds of this run.
pub fn drive_shear_cell<X: granflow_cells::driver::Experiment>(
    cell: &mut X,
    quiet: bool,
    checkpoint_every: u64,
    mut checkpoint: impl FnMut(&X, f64) -> anyhow::Result<()>,
) -> anyhow::Result<f64> {
    let bar = progress_bar(quiet, cell.progress().estimated_total_steps, 13);
    let t0 = std::time::Instant::now();
    let options = granflow_cells::driver::DriverOptions { chunk_steps: 1000, checkpoint_every };
    granflow_cells::driver::run(
        cell,
        &options,
        |p| {
            bar.set_length(p.estimated_total_steps);
            bar.set_position(p.step);
            bar.set_prefix(p.phase.name());
            if p.shear_time >= 0.0 {
                bar.set_message(format!("shearing {:.3} s", p.shear_time));
            }
        },
        |cell: &X| -> anyhow::Result<()> { checkpoint(cell, t0.elapsed().as_secs_f64()) },
    )?;
    bar.finish_and_clear();
    Ok(t0.elapsed().as_secs_f64())
}

/// Prints a warning naming the ratio when a time step `dt` (from the config key `field`,
/// accepted with `allow_large_time_step`) is above the `critical` time step.
pub fn warn_above_critical(dt: f64, critical: f64, field: &str) {
    if dt > critical {
        eprintln!(
            "warning: {field} = {dt:e} s is {:.2} times the critical time step {critical:.4e} s: \
             contacts are not resolved and the run may blow up (the health check stops it if it does)",
            dt / critical
        );
    }
}

/// Runs `f` on a rayon pool with `threads` threads (0 = rayon's default: all cores).
pub fn with_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> anyhow::Result<T> {
    // More workers than cores only adds contention (2000 threads took a minute for what one
    // did in 0.07 s); two are always allowed so that the thread-independence checks run on a
    // single-core machine.
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let limit = cores.max(2);
    if threads > limit {
        anyhow::bail!(
            "--threads {threads} is more than the {limit} this machine can use ({cores} cores); 0 uses all"
        );
    }
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
    Ok(pool.install(f))
}
