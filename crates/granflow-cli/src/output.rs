//! Files written by the commands: atomic writes, CSV tables, JSON summaries, TOML configs.
//!
//! Every result file is written to a temporary file in the same folder and renamed into place,
//! so an interrupted run leaves either the previous complete file or the new complete file,
//! never a truncated one.

// Some helpers serve subcommands that are not built yet.
#![allow(dead_code)]

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Context;
use serde::Serialize;

/// Creates the output folder (and its parents) if needed.
pub fn create_out_dir(dir: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating output folder {}", dir.display()))
}

/// Writes `bytes` to `path` atomically (temporary file in the same folder, fsync, rename).
pub fn atomic_write(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let tmp = temp_path(path);
    let result = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.with_context(|| format!("writing {}", path.display()))
}

/// Serialises `value` as pretty JSON (with a trailing newline) and writes it atomically.
pub fn write_json<T: Serialize + ?Sized>(path: &Path, value: &T) -> anyhow::Result<()> {
    let mut text = serde_json::to_string_pretty(value).context("serialising JSON")?;
    text.push('\n');
    atomic_write(path, text.as_bytes())
}

/// Builds a CSV table in memory and writes it atomically when [`CsvTable::save`] is called.
pub struct CsvTable {
    writer: csv::Writer<Vec<u8>>,
}

impl CsvTable {
    /// A table with the given header row.
    pub fn new<I, S>(header: I) -> anyhow::Result<Self>
    where
        I: IntoIterator<Item = S>,
        S: AsRef<[u8]>,
    {
        let mut writer = csv::Writer::from_writer(Vec::new());
        writer.write_record(header).context("writing CSV header")?;
        Ok(Self { writer })
    }

    /// Appends one row of already formatted cells.
    pub fn row<I, S>(&mut self, cells: I) -> anyhow::Result<()>
    where
        I: IntoIterator<Item = S>,
        S: AsRef<[u8]>,
    {
        self.writer.write_record(cells).context("writing CSV row")
    }

    /// Writes the table to `path` atomically.
    pub fn save(self, path: &Path) -> anyhow::Result<()> {
        let bytes = self.writer.into_inner().context("finishing CSV")?;
        atomic_write(path, &bytes)
    }
}

/// Formats a number for a CSV cell: shortest round-trip representation; empty for `None`.
pub fn cell(v: Option<f64>) -> String {
    match v {
        Some(x) => format!("{x}"),
        None => String::new(),
    }
}

fn temp_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp-{}", std::process::id()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces_and_leaves_no_temporaries() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("a.json");
        write_json(&p, &serde_json::json!({"x": 1})).expect("first");
        write_json(&p, &serde_json::json!({"x": 2})).expect("second");
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&p).expect("read")).expect("json");
        assert_eq!(v["x"], 2);
        assert_eq!(std::fs::read_dir(dir.path()).expect("dir").count(), 1);
    }

    #[test]
    fn csv_table_round_trips() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("t.csv");
        let mut t = CsvTable::new(["a", "b"]).expect("header");
        t.row([cell(Some(0.1)), cell(None)]).expect("row");
        t.save(&p).expect("save");
        assert_eq!(std::fs::read_to_string(&p).expect("read"), "a,b\n0.1,\n");
    }
}
