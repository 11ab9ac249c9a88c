//! `granflow`: dry granular flow from quasi-static to collisional — constitutive models, the
//! extended critical-state framework, steady inclined flow and DEM shear cells.
//!
//! Each subcommand lives in its own module with an `Args` struct (its flags) and a `run`
//! function; this file only dispatches.

mod campaign;
mod dem;
mod fit;
mod framework;
mod incline;
mod output;
mod relevance;
mod rheology_args;
mod settings;
mod state;

use clap::{Parser, Subcommand};

/// granflow: dry granular flow from quasi-static to collisional.
#[derive(Debug, Parser)]
#[command(name = "granflow", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Evaluate one constitutive model at one state (void ratio, shear velocity).
    State(state::Args),
    /// Tabulate and plot the extended critical-state framework for one or more models.
    Framework(framework::Args),
    /// Solve steady fully developed inclined flow (thesis Sec. 6.4) from a TOML config.
    Incline(incline::Args),
    /// Flow depth at which an avalanche (particle size, mean velocity) is in a model's state:
    /// when rate-dependent flow matters for a landslide (thesis Ch. 4).
    Relevance(relevance::Args),
    /// Discrete element simulations.
    #[command(subcommand)]
    Dem(dem::DemCommand),
    /// A grid of DEM experiments over any config keys, gathered into points.csv / .parquet;
    /// `campaign merge` gathers the shards of a job array.
    Campaign(campaign::Args),
    /// Fit the framework or a model to DEM points (a campaign's points.csv).
    #[command(subcommand)]
    Fit(fit::FitCommand),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::State(a) => state::run(a),
        Command::Framework(a) => framework::run(a),
        Command::Incline(a) => incline::run(a),
        Command::Relevance(a) => relevance::run(a),
        Command::Dem(c) => dem::run(c),
        Command::Fit(c) => fit::run(c),
        Command::Campaign(a) => campaign::run(a),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
