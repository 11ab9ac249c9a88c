//! `granflow state`: one constitutive-model state (issue: rheology).

/// Flags of `granflow state`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `granflow state`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`granflow state` is not implemented yet")
}
