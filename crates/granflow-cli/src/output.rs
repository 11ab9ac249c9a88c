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

/// Creates a folder (and its parents) if needed.
pub fn create_out_dir(dir: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating output folder {}", dir.display()))
}

/// The file that marks a folder as the output of a granflow run, and of which command.
pub const MANIFEST: &str = "granflow-run.json";

/// What a command may do with an output folder that already holds a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reuse {
    /// Refuse a folder that holds anything (the default).
    Refuse,
    /// Continue the run of the same command in it (`--resume`).
    Resume,
    /// Remove the earlier run's files of the same command, then write anew (`--force`).
    Replace,
}

impl Reuse {
    /// From the `--resume` and `--force` flags (not both).
    pub fn from_flags(resume: bool, force: bool) -> anyhow::Result<Self> {
        match (resume, force) {
            (true, true) => anyhow::bail!("--resume and --force exclude each other"),
            (true, false) => Ok(Reuse::Resume),
            (false, true) => Ok(Reuse::Replace),
            (false, false) => Ok(Reuse::Refuse),
        }
    }
}

#[derive(Debug, serde::Deserialize, Serialize)]
struct Manifest {
    command: String,
    granflow_version: String,
}

/// `name` matches `pattern`: the name itself, or with one `*` standing for any run of characters.
fn matches(pattern: &str, name: &str) -> bool {
    match pattern.split_once('*') {
        None => pattern == name,
        Some((pre, post)) => {
            name.len() >= pre.len() + post.len() && name.starts_with(pre) && name.ends_with(post)
        }
    }
}

/// Prepares `dir` for a run of `command` (e.g. `dem plane-shear`), whose outputs are the folder
/// entries matching `owned` (names, or patterns with one `*`; a folder's name is given without
/// a slash). A missing or empty folder is created and marked with [`MANIFEST`]. A folder that
/// holds anything is refused unless it holds a run of the same command and `reuse` says what to
/// do with it: continue it, or remove its files (those matching `owned`, the manifest and any
/// temporary files left by an interrupted write; nothing else) and start anew. A folder of
/// another command, or one without a manifest, is always refused: granflow never removes files
/// it did not write.
pub fn prepare_out_dir(dir: &Path, command: &str, owned: &[&str], reuse: Reuse) -> anyhow::Result<()> {
    let shown = dir.display();
    let empty = match std::fs::read_dir(dir) {
        Ok(mut entries) => entries.next().is_none(),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => true,
        Err(e) => return Err(e).with_context(|| format!("reading output folder {shown}")),
    };
    let manifest =
        Manifest { command: command.to_string(), granflow_version: env!("CARGO_PKG_VERSION").into() };
    if empty {
        if reuse == Reuse::Resume {
            anyhow::bail!("--resume: {shown} holds no run to continue");
        }
        create_out_dir(dir)?;
        return write_json(&dir.join(MANIFEST), &manifest);
    }
    let found: Option<Manifest> =
        std::fs::read_to_string(dir.join(MANIFEST)).ok().and_then(|t| serde_json::from_str(&t).ok());
    let Some(found) = found else {
        anyhow::bail!(
            "{shown} is not empty and holds no granflow run (no {MANIFEST}): choose an empty or new --out folder"
        );
    };
    if found.command != command {
        anyhow::bail!(
            "{shown} holds a run of `granflow {}`, not of `granflow {command}`: choose another --out folder",
            found.command
        );
    }
    match reuse {
        Reuse::Resume => Ok(()),
        Reuse::Refuse => {
            let unfinished = if dir.join("checkpoint.bin").exists() { " (with a checkpoint)" } else { "" };
            anyhow::bail!(
                "{shown} already holds a `granflow {command}` run{unfinished}: --force replaces it{}",
                if owned.iter().any(|o| ["checkpoint.bin", "campaign.json"].contains(o)) {
                    ", --resume continues it"
                } else {
                    ""
                }
            )
        }
        Reuse::Replace => {
            for entry in std::fs::read_dir(dir).with_context(|| format!("reading {shown}"))? {
                let entry = entry.with_context(|| format!("reading {shown}"))?;
                let name = entry.file_name().to_string_lossy().into_owned();
                let temporary = name.starts_with('.') && name.contains(".tmp-");
                if !(temporary || name == MANIFEST || owned.iter().any(|p| matches(p, &name))) {
                    continue;
                }
                let path = entry.path();
                let removed = if entry.file_type().map(|t| t.is_dir()).unwrap_or(false) {
                    std::fs::remove_dir_all(&path)
                } else {
                    std::fs::remove_file(&path)
                };
                removed.with_context(|| format!("--force: removing {}", path.display()))?;
            }
            write_json(&dir.join(MANIFEST), &manifest)
        }
    }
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
    fn output_folders_are_refused_continued_or_replaced_but_never_emptied_of_foreign_files() {
        let d = tempfile::tempdir().expect("tempdir");
        let out = d.path().join("run");
        let owned = ["summary.json", "vtk", "*.png", "checkpoint.bin"];
        prepare_out_dir(&out, "dem run", &owned, Reuse::Refuse).expect("new folder");
        for f in ["summary.json", "a.png", "notes.txt", ".a.png.tmp-7", "checkpoint.bin"] {
            std::fs::write(out.join(f), "x").expect("write");
        }
        std::fs::create_dir(out.join("vtk")).expect("mkdir");
        let e = prepare_out_dir(&out, "dem run", &owned, Reuse::Refuse).expect_err("refused").to_string();
        assert!(e.contains("--force replaces it") && e.contains("--resume continues it"), "{e}");
        let e =
            prepare_out_dir(&out, "incline", &owned, Reuse::Replace).expect_err("other command").to_string();
        assert!(e.contains("`granflow dem run`"), "{e}");
        prepare_out_dir(&out, "dem run", &owned, Reuse::Resume).expect("resume");
        prepare_out_dir(&out, "dem run", &owned, Reuse::Replace).expect("replace");
        let mut left: Vec<String> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        assert_eq!(left, vec![MANIFEST.to_string(), "notes.txt".to_string()]);
        // A folder that granflow did not write is never touched.
        let foreign = d.path().join("foreign");
        std::fs::create_dir(&foreign).unwrap();
        std::fs::write(foreign.join("thesis.pdf"), "x").unwrap();
        let e =
            prepare_out_dir(&foreign, "dem run", &owned, Reuse::Replace).expect_err("foreign").to_string();
        assert!(e.contains("holds no granflow run"), "{e}");
        assert!(foreign.join("thesis.pdf").exists());
        let e =
            prepare_out_dir(&d.path().join("none"), "dem run", &owned, Reuse::Resume).expect_err("nothing");
        assert!(e.to_string().contains("no run to continue"), "{e}");
    }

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
