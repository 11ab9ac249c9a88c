//! `granflow fit …`: the extended critical-state framework and constitutive-model parameters
//! fitted to DEM points (a campaign's `points.csv`).

mod framework;
mod model;

/// Fit subcommands.
#[derive(Debug, clap::Subcommand)]
pub enum FitCommand {
    /// Fit the extended critical-state framework (CSL, CIBL, supercritical lines, regimes;
    /// thesis Ch. 5) to DEM points.
    Framework(framework::Args),
    /// Fit a constitutive model's parameters to DEM points (thesis Sec. 6.3).
    Model(model::Args),
}

/// Dispatches a fit subcommand.
pub fn run(cmd: FitCommand) -> anyhow::Result<()> {
    match cmd {
        FitCommand::Framework(a) => framework::run(a),
        FitCommand::Model(a) => model::run(a),
    }
}
