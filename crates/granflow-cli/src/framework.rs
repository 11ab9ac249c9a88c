//! `granflow framework`: the four planes of the extended critical-state framework (issue: rheology).

/// Flags of `granflow framework`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `granflow framework`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`granflow framework` is not implemented yet")
}
