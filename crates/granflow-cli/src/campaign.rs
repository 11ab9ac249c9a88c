//! `granflow campaign CAMPAIGN.toml --out DIR [--jobs N] [--shard I/N] [--resume]`: a grid of
//! shear-cell experiments, each in its own folder, gathered into `points.csv` and
//! `points.parquet`; `granflow campaign merge DIR… --out DIR` gathers the shards of a job array.
//!
//! Layout of DIR (docs/campaigns.md): `campaign.json` (the expanded points, the base config and
//! the shard: what `--resume` and `merge` check against), `points/<name>.toml` (each point's
//! full config: `granflow dem plane-shear points/p0003.toml --out …` reruns it alone),
//! `points/<name>/` (the cell command's outputs and checkpoints, plus `point.json`: the
//! point's status), `points.csv` and `points.parquet` (rewritten after every finished point).
//!
//! Nothing is lost: a point is `done` only once its cell command has returned and
//! `point.json` says so (atomic writes throughout); `--resume` skips done points, continues an
//! interrupted point from its own checkpoint (bit-identically), and retries failed points.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{Context, bail};
use granflow_campaign::{
    CampaignConfig, CellKind, PointRow, PointSpec, PointStatus, PointsTable, Shard, merge_tables,
};
use granflow_cells::chute::ChuteConfig;
use granflow_cells::plane_shear::{PlaneShearCell, PlaneShearConfig};
use granflow_cells::ring_shear::RingShearConfig;
use serde::{Deserialize, Serialize};

use crate::dem::{chute, plane_shear, ring_shear};
use crate::output::{Reuse, atomic_write, prepare_out_dir, write_json};
use crate::settings::SetArgs;

/// Flags of `granflow campaign`.
#[derive(Debug, clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct Args {
    /// `merge`: gather the shards' folders into one table.
    #[command(subcommand)]
    pub merge: Option<Sub>,
    /// The campaign file (docs/campaigns.md; examples/campaigns/).
    #[arg(required = true)]
    pub campaign: Option<PathBuf>,
    /// Output folder.
    #[arg(long, required = true)]
    pub out: Option<PathBuf>,
    /// Points run at once, one thread each (default: the number of cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Run only the I-th of N disjoint subsets of the points (1 ≤ I ≤ N), e.g. a job array's
    /// task; `granflow campaign merge` gathers the shards.
    #[arg(long)]
    pub shard: Option<String>,
    /// Continue the campaign in OUT: finished points are kept, interrupted ones continue from
    /// their checkpoints, failed ones are retried.
    #[arg(long)]
    pub resume: bool,
    /// Replace the earlier campaign in OUT (its files only).
    #[arg(long)]
    pub force: bool,
    /// Steps between a point's checkpoints (0 = only at its end).
    #[arg(long, default_value_t = 50_000)]
    pub checkpoint_every: u64,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// `granflow campaign merge`.
#[derive(Debug, clap::Subcommand)]
pub enum Sub {
    /// Gather the folders of a campaign's shards into one points.csv and points.parquet.
    Merge(MergeArgs),
}

/// Flags of `granflow campaign merge`.
#[derive(Debug, clap::Args)]
pub struct MergeArgs {
    /// The shards' output folders (all of one campaign).
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Output folder of the merged table.
    #[arg(long)]
    pub out: PathBuf,
    /// Replace an earlier merge in OUT.
    #[arg(long)]
    pub force: bool,
}

/// What `campaign.json` records: enough to check that a resumed or merged folder belongs to
/// the same campaign.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct CampaignRecord {
    granflow_version: String,
    cell: CellKind,
    axis_keys: Vec<String>,
    /// The base config of every point (base_config with `[base]` merged in), as JSON.
    base: serde_json::Value,
    points: Vec<PointSpec>,
    shard: Shard,
}

impl CampaignRecord {
    fn same_campaign(&self, other: &CampaignRecord) -> bool {
        self.cell == other.cell
            && self.axis_keys == other.axis_keys
            && self.base == other.base
            && self.points == other.points
    }
}

/// A point's status file, `points/<name>/point.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct PointRecord {
    status: PointStatus,
    #[serde(default)]
    error: Option<String>,
}

const POINT_FILE: &str = "point.json";
const OWNED: &[&str] = &["campaign.json", "points.csv", "points.parquet", "points"];

/// Runs `granflow campaign` (or `merge`).
pub fn run(args: Args) -> anyhow::Result<()> {
    if let Some(Sub::Merge(m)) = args.merge {
        return merge(m);
    }
    let (Some(path), Some(out)) = (args.campaign.clone(), args.out.clone()) else {
        bail!("granflow campaign CAMPAIGN.toml --out DIR (or granflow campaign merge DIR… --out DIR)");
    };
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(&path).with_context(|| format!("reading {shown}"))?;
    let cfg = CampaignConfig::from_toml(&text, &shown)?;
    let mut base = match &cfg.campaign.base_config {
        Some(rel) => {
            let p = path.parent().unwrap_or(Path::new(".")).join(rel);
            let t = std::fs::read_to_string(&p)
                .with_context(|| format!("{shown}: campaign.base_config: reading {}", p.display()))?;
            granflow_config::parse_toml(&t, &p.display().to_string())?
        }
        None => toml::Table::new(),
    };
    merge_tables(&mut base, &cfg.base);
    let points = cfg.points().with_context(|| shown.clone())?;
    // Every point's config is checked before anything runs.
    for p in &points {
        let table = p.config_table(&base)?;
        check_point_config(cfg.campaign.cell, table).with_context(|| format!("{shown}: point {}", p.name))?;
    }
    let shard = match &args.shard {
        Some(s) => Shard::parse(s)?,
        None => Shard::ALL,
    };
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = args.jobs.unwrap_or(cores);
    if jobs == 0 || jobs > 1024 {
        bail!("--jobs {jobs} is out of range 1 … 1024 (default: the {cores} cores)");
    }
    let record = CampaignRecord {
        granflow_version: env!("CARGO_PKG_VERSION").into(),
        cell: cfg.campaign.cell,
        axis_keys: cfg.axis_keys(),
        base: serde_json::to_value(&base).context("base config")?,
        points,
        shard,
    };
    prepare_out_dir(&out, "campaign", OWNED, Reuse::from_flags(args.resume, args.force)?)?;
    let rec_path = out.join("campaign.json");
    if args.resume && rec_path.exists() {
        let old: CampaignRecord = serde_json::from_str(
            &std::fs::read_to_string(&rec_path).with_context(|| format!("reading {}", rec_path.display()))?,
        )
        .with_context(|| format!("--resume: {} is not a campaign record", rec_path.display()))?;
        if !old.same_campaign(&record) {
            bail!("--resume: {shown} describes another campaign than {}", rec_path.display());
        }
        if old.shard != record.shard {
            bail!("--resume: {} ran shard {}, not {}", out.display(), old.shard, record.shard);
        }
    }
    write_json(&rec_path, &record)?;
    let dir = out.join("points");
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let mine: Vec<PointSpec> = shard.select(&record.points).into_iter().cloned().collect();
    for p in &mine {
        let table = p.config_table(&base)?;
        let text = toml::to_string(&table).context("point config")?;
        let header = format!(
            "# Point {} of campaign {shown}: {}\n",
            p.name,
            p.settings.iter().map(|(k, v)| format!("{k} = {v}")).collect::<Vec<_>>().join(", ")
        );
        atomic_write(&dir.join(format!("{}.toml", p.name)), format!("{header}{text}").as_bytes())?;
    }
    run_points(&out, &record, &mine, jobs, &args)
}

/// Parses and validates a point's config as the cell's command will.
fn check_point_config(cell: CellKind, table: toml::Table) -> anyhow::Result<()> {
    match cell {
        CellKind::PlaneShear => {
            let c: PlaneShearConfig = granflow_config::from_table(table, "point")?;
            c.validate()?;
        }
        CellKind::Chute => {
            let c: ChuteConfig = granflow_config::from_table(table, "point")?;
            c.validate()?;
        }
        CellKind::RingShear => {
            let c: RingShearConfig = granflow_config::from_table(table, "point")?;
            c.validate()?;
        }
    }
    Ok(())
}

fn point_dir(out: &Path, p: &PointSpec) -> PathBuf {
    out.join("points").join(&p.name)
}

fn read_status(out: &Path, p: &PointSpec) -> PointRecord {
    std::fs::read_to_string(point_dir(out, p).join(POINT_FILE))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or(PointRecord { status: PointStatus::Pending, error: None })
}

/// The table row of a point as its folder holds it.
fn read_row(out: &Path, p: &PointSpec) -> anyhow::Result<PointRow> {
    let st = read_status(out, p);
    let summary = if st.status == PointStatus::Done {
        let path = point_dir(out, p).join("summary.json");
        let v: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?,
        )
        .with_context(|| format!("{} is not JSON", path.display()))?;
        match v {
            serde_json::Value::Object(m) => m,
            _ => bail!("{} is not a JSON object", path.display()),
        }
    } else {
        serde_json::Map::new()
    };
    Ok(PointRow { spec: p.clone(), status: st.status, summary, error: st.error })
}

fn write_table(out: &Path, record: &CampaignRecord, points: &[PointSpec]) -> anyhow::Result<()> {
    let rows = points.iter().map(|p| read_row(out, p)).collect::<anyhow::Result<Vec<_>>>()?;
    let table = PointsTable::new(record.axis_keys.clone(), rows)?;
    atomic_write(&out.join("points.csv"), table.to_csv()?.as_bytes())?;
    atomic_write(&out.join("points.parquet"), &table.to_parquet()?)
}

/// Runs one point with its cell's command (one thread, no progress bar).
fn run_point(out: &Path, record: &CampaignRecord, p: &PointSpec, args: &Args) -> anyhow::Result<()> {
    let pdir = point_dir(out, p);
    let config = out.join("points").join(format!("{}.toml", p.name));
    let resume = pdir.join("checkpoint.bin").exists();
    // A folder left by a run killed before its first checkpoint is replaced.
    let force = !resume && pdir.join(crate::output::MANIFEST).exists();
    match record.cell {
        CellKind::PlaneShear => {
            let start = match (p.starts_from, resume) {
                (Some(prev), false) => {
                    let prev = &record.points[prev];
                    if read_status(out, prev).status != PointStatus::Done {
                        bail!("it starts from point {}, which did not finish", prev.name);
                    }
                    let ck = point_dir(out, prev).join("checkpoint.bin");
                    let bytes = std::fs::read(&ck).with_context(|| format!("reading {}", ck.display()))?;
                    let (cell, _) = PlaneShearCell::from_checkpoint(&bytes)
                        .with_context(|| format!("{}", ck.display()))?;
                    let cfg: PlaneShearConfig = crate::settings::read_config(&config, &[])?;
                    Some(cell.continue_with(cfg)?)
                }
                _ => None,
            };
            plane_shear::run_from(
                plane_shear::Args {
                    config,
                    out: pdir,
                    resume,
                    threads: 1,
                    checkpoint_every: args.checkpoint_every,
                    quiet: true,
                    set: SetArgs::default(),
                    force,
                    allow_large_time_step: false,
                },
                start,
            )
        }
        CellKind::Chute => chute::run(chute::Args {
            config,
            out: pdir,
            resume,
            threads: 1,
            checkpoint_every: args.checkpoint_every,
            quiet: true,
            set: SetArgs::default(),
            force,
        }),
        CellKind::RingShear => ring_shear::run(ring_shear::Args {
            config,
            out: pdir,
            resume,
            threads: 1,
            checkpoint_every: args.checkpoint_every,
            quiet: true,
            set: SetArgs::default(),
            force,
            allow_large_time_step: false,
        }),
    }
}

fn run_points(
    out: &Path,
    record: &CampaignRecord,
    mine: &[PointSpec],
    jobs: usize,
    args: &Args,
) -> anyhow::Result<()> {
    // Chains (a stepped series runs in order; other points are chains of one), in campaign order.
    let mut chains: Vec<Vec<PointSpec>> = Vec::new();
    for p in mine {
        match chains.iter_mut().find(|c| c[0].chain == p.chain) {
            Some(c) => c.push(p.clone()),
            None => chains.push(vec![p.clone()]),
        }
    }
    let total = mine.len() as u64;
    let done_before = mine.iter().filter(|p| read_status(out, p).status == PointStatus::Done).count() as u64;
    let bar = if args.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new(total);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "campaign {bar:30} {pos}/{len} points  {msg}  elapsed {elapsed}  ETA {eta}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    };
    bar.set_position(done_before);
    bar.reset_eta();
    let queue = Mutex::new(chains.into_iter().collect::<VecDeque<_>>());
    let table_lock = Mutex::new(());
    let failures = Mutex::new(Vec::<String>::new());
    let t0 = Instant::now();
    let worker = || -> anyhow::Result<()> {
        loop {
            let Some(chain) = queue.lock().map_err(|_| anyhow::anyhow!("a worker panicked"))?.pop_front()
            else {
                return Ok(());
            };
            for p in &chain {
                if read_status(out, p).status == PointStatus::Done {
                    continue;
                }
                bar.set_message(format!("running {}", p.name));
                let result = run_point(out, record, p, args);
                let st = match &result {
                    Ok(()) => PointRecord { status: PointStatus::Done, error: None },
                    Err(e) => {
                        let msg = format!("{e:#}");
                        failures
                            .lock()
                            .map_err(|_| anyhow::anyhow!("a worker panicked"))?
                            .push(format!("{}: {msg}", p.name));
                        PointRecord { status: PointStatus::Failed, error: Some(msg) }
                    }
                };
                std::fs::create_dir_all(point_dir(out, p))?;
                write_json(&point_dir(out, p).join(POINT_FILE), &st)?;
                {
                    let _guard = table_lock.lock().map_err(|_| anyhow::anyhow!("a worker panicked"))?;
                    write_table(out, record, mine)?;
                }
                bar.inc(1);
            }
        }
    };
    let results: Vec<anyhow::Result<()>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..jobs.min(mine.len().max(1))).map(|_| s.spawn(worker)).collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|_| Err(anyhow::anyhow!("a worker panicked"))))
            .collect()
    });
    bar.finish_and_clear();
    for r in results {
        r?;
    }
    write_table(out, record, mine)?;
    let failures = failures.into_inner().unwrap_or_default();
    if !args.quiet {
        eprintln!(
            "campaign: {} points ({} run now) in {:.1} s; table: {}",
            total,
            total - done_before,
            t0.elapsed().as_secs_f64(),
            out.join("points.csv").display()
        );
    }
    if !failures.is_empty() {
        bail!(
            "{} of {} points failed (their rows in points.csv say why; --resume retries them):\n  {}",
            failures.len(),
            total,
            failures.join("\n  ")
        );
    }
    Ok(())
}

/// `granflow campaign merge`: one table from the folders of a campaign's shards.
fn merge(args: MergeArgs) -> anyhow::Result<()> {
    let mut first: Option<CampaignRecord> = None;
    let mut rows: Vec<PointRow> = Vec::new();
    let mut shards = Vec::new();
    for dir in &args.dirs {
        let p = dir.join("campaign.json");
        let rec: CampaignRecord = serde_json::from_str(
            &std::fs::read_to_string(&p)
                .with_context(|| format!("reading {} (is it a campaign folder?)", p.display()))?,
        )
        .with_context(|| format!("{} is not a campaign record", p.display()))?;
        if let Some(f) = &first
            && !f.same_campaign(&rec)
        {
            bail!("{} holds another campaign than {}", dir.display(), args.dirs[0].display());
        }
        if shards.contains(&rec.shard) {
            bail!("shard {} is given twice ({})", rec.shard, dir.display());
        }
        shards.push(rec.shard);
        for spec in rec.shard.select(&rec.points) {
            rows.push(read_row(dir, spec)?);
        }
        first.get_or_insert(rec);
    }
    let Some(rec) = first else { bail!("no folders to merge") };
    let table = PointsTable::new(rec.axis_keys.clone(), rows)?;
    let got = table.rows().len();
    prepare_out_dir(
        &args.out,
        "campaign merge",
        &["points.csv", "points.parquet", "merge.json"],
        Reuse::from_flags(false, args.force)?,
    )?;
    atomic_write(&args.out.join("points.csv"), table.to_csv()?.as_bytes())?;
    atomic_write(&args.out.join("points.parquet"), &table.to_parquet()?)?;
    let done = table.rows().iter().filter(|r| r.status == PointStatus::Done).count();
    write_json(
        &args.out.join("merge.json"),
        &serde_json::json!({
            "shards": shards.iter().map(|s| s.to_string()).collect::<Vec<_>>(),
            "points": rec.points.len(),
            "points_in_shards": got,
            "points_done": done,
            "folders": args.dirs.iter().map(|d| d.display().to_string()).collect::<Vec<_>>(),
        }),
    )?;
    if got < rec.points.len() {
        eprintln!(
            "warning: the shards given hold {got} of the campaign's {} points (shards {} of {})",
            rec.points.len(),
            shards.iter().map(|s| s.index.to_string()).collect::<Vec<_>>().join(", "),
            rec.shard.count
        );
    }
    Ok(())
}
