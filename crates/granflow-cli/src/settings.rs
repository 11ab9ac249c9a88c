//! One override syntax for every command (the reading itself is `granflow-config`): `--set KEY=VALUE`, where KEY is the dotted path of a
//! key in the command's config (`shear.bottom_velocity`, `rheology.params.beta1.m2`, or for
//! `state`/`framework` the keys of a `--params` file such as `beta1.m2`), and VALUE is a TOML
//! value (`5`, `1e-3`, `true`, `[0, 0, -9.81]`, `"pfc"`; a bare word is taken as a string).
//! The overrides are applied to the file's table before it is read, so the schema of the
//! library crate checks them like any key of the file: unknown keys, wrong types and values out
//! of range give the same errors.

use std::path::Path;

use serde::de::DeserializeOwned;

/// The `--set` flag.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct SetArgs {
    /// Override one key of the config: KEY=VALUE, KEY the dotted path (e.g.
    /// `shear.bottom_velocity=5`), VALUE a TOML value; repeat for several keys.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

/// Applies `--set` assignments to a config table ([`granflow_config::apply_sets`]).
pub fn apply_sets(table: &mut toml::Table, sets: &[String]) -> anyhow::Result<()> {
    Ok(granflow_config::apply_sets(table, sets)?)
}

/// Reads a TOML config file into its schema `T`, with `--set` overrides applied
/// ([`granflow_config::read_config`]). Errors name the file and the key (and the line, for a file
/// read without overrides).
pub fn read_config<T: DeserializeOwned>(path: &Path, sets: &[String]) -> anyhow::Result<T> {
    Ok(granflow_config::read_config(path, sets)?)
}

/// Reads a config table (e.g. one built from `--set` alone) into its schema `T`.
pub fn from_table<T: DeserializeOwned>(table: toml::Table) -> anyhow::Result<T> {
    Ok(granflow_config::from_table(table, "--set")?)
}
