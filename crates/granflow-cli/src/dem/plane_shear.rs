//! `granflow dem plane-shear`.

/// Flags of `granflow dem plane-shear`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `granflow dem plane-shear`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("`granflow dem plane-shear` is not implemented yet")
}
