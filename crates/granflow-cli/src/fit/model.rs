//! `granflow fit model POINTS --out DIR` (being written).

use std::path::PathBuf;

/// Flags of `granflow fit model`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The points table (a campaign's points.csv).
    pub points: PathBuf,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs `granflow fit model`.
pub fn run(args: Args) -> anyhow::Result<()> {
    anyhow::bail!("granflow fit model is not built yet ({} not read)", args.points.display())
}
