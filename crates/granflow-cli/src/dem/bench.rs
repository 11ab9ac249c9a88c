//! `granflow dem bench`.

/// Flags of `granflow dem bench`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `granflow dem bench`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`granflow dem bench` is not implemented yet")
}
