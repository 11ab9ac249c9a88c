//! `granflow dem …`: discrete element simulations.

mod bench;
mod plane_shear;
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
}

/// Dispatches a DEM subcommand.
pub fn run(cmd: DemCommand) -> anyhow::Result<()> {
    match cmd {
        DemCommand::Run(a) => run::run(a),
        DemCommand::Bench(a) => bench::run(a),
        DemCommand::PlaneShear(a) => plane_shear::run(a),
    }
}
