//! `granflow dem …`: discrete element simulations.

mod bench;
pub mod chute;
pub mod plane_shear;
pub mod ring_shear;
mod run;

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
