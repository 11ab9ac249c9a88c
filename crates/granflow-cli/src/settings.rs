//! One override syntax for every command: `--set KEY=VALUE`, where KEY is the dotted path of a
//! key in the command's config (`shear.bottom_velocity`, `rheology.params.beta1.m2`, or for
//! `state`/`framework` the keys of a `--params` file such as `beta1.m2`), and VALUE is a TOML
//! value (`5`, `1e-3`, `true`, `[0, 0, -9.81]`, `"pfc"`; a bare word is taken as a string).
//! The overrides are applied to the file's table before it is read, so the schema of the
//! library crate checks them like any key of the file: unknown keys, wrong types and values out
//! of range give the same errors.

use std::path::Path;

use anyhow::{Context, bail};
use serde::de::DeserializeOwned;

/// The `--set` flag.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct SetArgs {
    /// Override one key of the config: KEY=VALUE, KEY the dotted path (e.g.
    /// `shear.bottom_velocity=5`), VALUE a TOML value; repeat for several keys.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

/// Parses `KEY=VALUE` into the dotted path and the TOML value.
fn parse_assignment(s: &str) -> anyhow::Result<(Vec<String>, toml::Value)> {
    let (key, raw) = s.split_once('=').with_context(|| format!("--set {s}: expected KEY=VALUE"))?;
    let key = key.trim();
    let path: Vec<String> = key.split('.').map(|p| p.trim().to_string()).collect();
    if path.iter().any(|p| p.is_empty()) {
        bail!("--set {s}: the key `{key}` has an empty part");
    }
    let raw = raw.trim();
    let value = match toml::from_str::<toml::Table>(&format!("v = {raw}")) {
        Ok(mut t) => t.remove("v").context("parsed value")?,
        // Not a TOML value: a bare word such as `mu-i` or `pfc` is a string.
        Err(_) => toml::Value::String(raw.to_string()),
    };
    Ok((path, value))
}

/// Applies `--set` assignments to a config table, creating intermediate tables as needed.
pub fn apply_sets(table: &mut toml::Table, sets: &[String]) -> anyhow::Result<()> {
    for s in sets {
        let (path, value) = parse_assignment(s)?;
        let (last, parents) = path.split_last().context("empty key")?;
        let mut t = &mut *table;
        for (k, part) in parents.iter().enumerate() {
            let entry = t.entry(part.clone()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
            t = match entry {
                toml::Value::Table(inner) => inner,
                _ => bail!("--set {s}: `{}` is a value, not a table", parents[..=k].join(".")),
            };
        }
        t.insert(last.clone(), value);
    }
    Ok(())
}

/// Reads a TOML config file into its schema `T`, with `--set` overrides applied. Errors name
/// the file and the key (and the line, for a file read without overrides).
pub fn read_config<T: DeserializeOwned>(path: &Path, sets: &[String]) -> anyhow::Result<T> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    if sets.is_empty() {
        return toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()));
    }
    let mut table: toml::Table =
        toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    apply_sets(&mut table, sets)?;
    from_table(table).with_context(|| format!("{} with --set {}", path.display(), sets.join(" --set ")))
}

/// Reads a config table (e.g. one built from `--set` alone) into its schema `T`.
pub fn from_table<T: DeserializeOwned>(table: toml::Table) -> anyhow::Result<T> {
    toml::Value::Table(table).try_into().map_err(|e| anyhow::anyhow!("{e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, PartialEq, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Shear {
        bottom_velocity: f64,
        mode: Option<String>,
    }

    #[derive(Debug, PartialEq, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Conf {
        shear: Shear,
        gravity: Option<[f64; 3]>,
    }

    fn load(file: &str, sets: &[&str]) -> anyhow::Result<Conf> {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("c.toml");
        std::fs::write(&p, file).expect("write");
        read_config(&p, &sets.iter().map(|s| s.to_string()).collect::<Vec<_>>())
    }

    #[test]
    fn a_file_without_overrides_names_the_unknown_key_and_its_line() {
        let e = load("[shear]\nbottom_velocity = 1.0\nangel = 2.0\n", &[]).expect_err("unknown key");
        let msg = format!("{e:#}");
        assert!(msg.contains("angel") && msg.contains("line 3"), "{msg}");
    }

    #[test]
    fn overrides_replace_and_add_keys_with_typed_values() {
        let c = load(
            "[shear]\nbottom_velocity = 1.0\n",
            &["shear.bottom_velocity=5", "shear.mode=pfc", "gravity=[0, 0, -9.81]"],
        )
        .expect("load");
        assert_eq!(c.shear, Shear { bottom_velocity: 5.0, mode: Some("pfc".into()) });
        assert_eq!(c.gravity, Some([0.0, 0.0, -9.81]));
    }

    #[test]
    fn overrides_are_checked_by_the_schema() {
        let base = "[shear]\nbottom_velocity = 1.0\n";
        let e = load(base, &["shear.bottom_velocty=5"]).expect_err("unknown key").to_string();
        assert!(format!("{e:#}").contains("bottom_velocty") || e.contains("--set"), "{e}");
        let e = load(base, &["shear.bottom_velocity=fast"]).expect_err("type");
        assert!(format!("{e:#}").contains("invalid type"), "{e:#}");
        let e = load(base, &["shear.bottom_velocity.x=1"]).expect_err("not a table");
        assert!(e.to_string().contains("`shear.bottom_velocity` is a value"), "{e}");
        assert!(load(base, &["shear"]).expect_err("no =").to_string().contains("KEY=VALUE"));
        assert!(load(base, &["shear..x=1"]).expect_err("empty").to_string().contains("empty part"));
    }
}
