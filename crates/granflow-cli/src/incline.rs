//! `granflow incline`: steady fully developed inclined flow (issue: incline solver).

/// Flags of `granflow incline`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `granflow incline`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`granflow incline` is not implemented yet")
}
