//! One way to read every granflow config, shared by the command-line tool and the Python
//! package: a TOML file (or a JSON object, for configs given as Python dicts) is read into a
//! table, dotted-key overrides are applied to that table, and only then is the table read into
//! the schema of the library crate that owns the concept (`#[serde(deny_unknown_fields)]`), so
//! an override is checked like any key of the file: unknown keys, wrong types and values out of
//! range give the same errors.
//!
//! Override syntax (`--set KEY=VALUE` on the command line): KEY is the dotted path of a key
//! (`shear.bottom_velocity`, `rheology.params.beta1.m2`), VALUE a TOML value (`5`, `1e-3`,
//! `true`, `[0, 0, -9.81]`, `"pfc"`; a bare word is taken as a string).

use std::path::Path;

use serde::de::DeserializeOwned;

/// A config that could not be read; the message names the source (file or `python`) and the key.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct ConfigError(pub String);

/// Result of this crate.
pub type Result<T> = std::result::Result<T, ConfigError>;

fn err(msg: impl Into<String>) -> ConfigError {
    ConfigError(msg.into())
}

/// Parses `KEY=VALUE` into the dotted path and the TOML value.
pub fn parse_assignment(s: &str) -> Result<(Vec<String>, toml::Value)> {
    let (key, raw) = s.split_once('=').ok_or_else(|| err(format!("--set {s}: expected KEY=VALUE")))?;
    let path = split_key(key.trim()).map_err(|e| err(format!("--set {s}: {e}")))?;
    let raw = raw.trim();
    let value = match toml::from_str::<toml::Table>(&format!("v = {raw}")) {
        Ok(mut t) => t.remove("v").ok_or_else(|| err("parsed value"))?,
        // Not a TOML value: a bare word such as `mu-i` or `pfc` is a string.
        Err(_) => toml::Value::String(raw.to_string()),
    };
    Ok((path, value))
}

/// Splits a dotted key into its parts, refusing empty ones.
pub fn split_key(key: &str) -> Result<Vec<String>> {
    let path: Vec<String> = key.split('.').map(|p| p.trim().to_string()).collect();
    if path.iter().any(String::is_empty) {
        return Err(err(format!("the key `{key}` has an empty part")));
    }
    Ok(path)
}

/// Sets the key at the dotted `path` of a table to `value`, creating intermediate tables.
pub fn set_path(table: &mut toml::Table, path: &[String], value: toml::Value) -> Result<()> {
    let (last, parents) = path.split_last().ok_or_else(|| err("empty key"))?;
    let mut t = &mut *table;
    for (k, part) in parents.iter().enumerate() {
        let entry = t.entry(part.clone()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = match entry {
            toml::Value::Table(inner) => inner,
            _ => return Err(err(format!("`{}` is a value, not a table", parents[..=k].join(".")))),
        };
    }
    t.insert(last.clone(), value);
    Ok(())
}

/// Applies `KEY=VALUE` assignments to a config table, creating intermediate tables as needed.
pub fn apply_sets(table: &mut toml::Table, sets: &[String]) -> Result<()> {
    for s in sets {
        let (path, value) = parse_assignment(s)?;
        set_path(table, &path, value).map_err(|e| err(format!("--set {s}: {e}")))?;
    }
    Ok(())
}

/// Reads a TOML text into a table; errors name `source` (and the line).
pub fn parse_toml(text: &str, source: &str) -> Result<toml::Table> {
    toml::from_str(text).map_err(|e| err(format!("{source}: {e}")))
}

/// Reads a JSON object (a config given as a Python dict) into a TOML table; `null` values are
/// refused (TOML has none: leave the key out instead).
pub fn table_from_json(text: &str, source: &str) -> Result<toml::Table> {
    let value: serde_json::Value = serde_json::from_str(text).map_err(|e| err(format!("{source}: {e}")))?;
    table_from_json_value(value, source)
}

/// As [`table_from_json`], from a parsed value.
pub fn table_from_json_value(value: serde_json::Value, source: &str) -> Result<toml::Table> {
    match json_to_toml(value, source, "")? {
        toml::Value::Table(t) => Ok(t),
        _ => Err(err(format!("{source}: a config is a table of keys, not a single value"))),
    }
}

fn json_to_toml(value: serde_json::Value, source: &str, at: &str) -> Result<toml::Value> {
    use serde_json::Value as J;
    let key = |k: &str| if at.is_empty() { k.to_string() } else { format!("{at}.{k}") };
    Ok(match value {
        J::Null => {
            return Err(err(format!(
                "{source}: `{}` is None/null; leave the key out for its default",
                if at.is_empty() { "the config" } else { at }
            )));
        }
        J::Bool(b) => toml::Value::Boolean(b),
        J::Number(n) => match n.as_i64() {
            Some(i) => toml::Value::Integer(i),
            None => toml::Value::Float(n.as_f64().ok_or_else(|| err(format!("{source}: `{at}`: {n}")))?),
        },
        J::String(s) => toml::Value::String(s),
        J::Array(a) => toml::Value::Array(
            a.into_iter()
                .enumerate()
                .map(|(i, v)| json_to_toml(v, source, &format!("{at}[{i}]")))
                .collect::<Result<_>>()?,
        ),
        J::Object(o) => {
            let mut t = toml::Table::new();
            for (k, v) in o {
                let v = json_to_toml(v, source, &key(&k))?;
                t.insert(k, v);
            }
            toml::Value::Table(t)
        }
    })
}

/// Reads a config table into its schema `T`; errors name `source` and the key.
pub fn from_table<T: DeserializeOwned>(table: toml::Table, source: &str) -> Result<T> {
    toml::Value::Table(table).try_into().map_err(|e| err(format!("{source}: {e}")))
}

/// Reads a TOML config file into its schema `T`, with `KEY=VALUE` overrides applied. Errors
/// name the file and the key (and the line, for a file read without overrides).
pub fn read_config<T: DeserializeOwned>(path: &Path, sets: &[String]) -> Result<T> {
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| err(format!("reading {shown}: {e}")))?;
    if sets.is_empty() {
        return toml::from_str(&text).map_err(|e| err(format!("{shown}: {e}")));
    }
    let mut table = parse_toml(&text, &shown)?;
    apply_sets(&mut table, sets)?;
    from_table(table, &format!("{shown} with --set {}", sets.join(" --set ")))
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

    fn load(file: &str, sets: &[&str]) -> Result<Conf> {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("c.toml");
        std::fs::write(&p, file).expect("write");
        read_config(&p, &sets.iter().map(|s| s.to_string()).collect::<Vec<_>>())
    }

    #[test]
    fn a_file_without_overrides_names_the_unknown_key_and_its_line() {
        let e = load("[shear]\nbottom_velocity = 1.0\nangel = 2.0\n", &[]).expect_err("unknown key");
        assert!(e.0.contains("angel") && e.0.contains("line 3"), "{e}");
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
        let e = load(base, &["shear.bottom_velocty=5"]).expect_err("unknown key");
        assert!(e.0.contains("bottom_velocty") && e.0.contains("--set"), "{e}");
        let e = load(base, &["shear.bottom_velocity=fast"]).expect_err("type");
        assert!(e.0.contains("invalid type"), "{e}");
        let e = load(base, &["shear.bottom_velocity.x=1"]).expect_err("not a table");
        assert!(e.0.contains("`shear.bottom_velocity` is a value"), "{e}");
        assert!(load(base, &["shear"]).expect_err("no =").0.contains("KEY=VALUE"));
        assert!(load(base, &["shear..x=1"]).expect_err("empty").0.contains("empty part"));
    }

    #[test]
    fn json_objects_read_like_toml_and_null_is_named() {
        let t = table_from_json(
            r#"{"shear": {"bottom_velocity": 2, "mode": "pfc"}, "gravity": [0, 0, -9.81]}"#,
            "python",
        )
        .expect("json");
        let c: Conf = from_table(t, "python").expect("schema");
        assert_eq!(c.shear, Shear { bottom_velocity: 2.0, mode: Some("pfc".into()) });
        let e = table_from_json(r#"{"shear": {"bottom_velocity": null}}"#, "python").expect_err("null");
        assert!(e.0.contains("shear.bottom_velocity") && e.0.contains("None"), "{e}");
        let e = from_table::<Conf>(
            table_from_json(r#"{"shear": {"speed": 1}}"#, "python").expect("json"),
            "python",
        )
        .expect_err("unknown");
        assert!(e.0.contains("python") && e.0.contains("speed"), "{e}");
        assert!(table_from_json("[1, 2]", "python").is_err());
    }
}
