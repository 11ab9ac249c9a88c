//! `granflow dem run`.

/// Flags of `granflow dem run`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `granflow dem run`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`granflow dem run` is not implemented yet")
}
