//! `granflow dem bench PROBLEM`: engine throughput on a named problem, as one JSON line.
//!
//! The timed part is the step loop only (as LAMMPS's "Loop time"): the set-up, the first force
//! pass and neighbour build happen before the clock starts.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, bail};
use granflow_dem::problems;

/// Benchmark problems.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum Problem {
    /// LAMMPS `bench/in.chute` (32,000 spheres, gran/hooke/history, LJ units); needs `--data`.
    ChuteHooke,
    /// The same state in SI units (d = 0.04 m) with Hertz-Mindlin and the Table 3.1 material; needs `--data`.
    ChuteHertz,
    /// 912 spheres in a plane-shear-like dense periodic box (thesis App. A.1 geometry).
    ShearCell,
}

/// Flags of `granflow dem bench`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The problem to run.
    #[arg(value_enum)]
    problem: Problem,
    /// LAMMPS data file for the chute problems (gzip accepted), e.g.
    /// ../shared/bench/lammps-chute/data.chute.gz.
    #[arg(long)]
    data: Option<PathBuf>,
    /// Steps to time.
    #[arg(long, default_value_t = 1000)]
    steps: u64,
    /// Worker threads (0 = all cores).
    #[arg(long, default_value_t = 1)]
    threads: usize,
}

/// Runs `granflow dem bench`.
pub fn run(args: Args) -> anyhow::Result<()> {
    if args.steps == 0 {
        bail!("--steps must be at least 1");
    }
    let name = match args.problem {
        Problem::ChuteHooke => "chute-hooke",
        Problem::ChuteHertz => "chute-hertz",
        Problem::ShearCell => "shear-cell",
    };
    let data = match args.problem {
        Problem::ChuteHooke | Problem::ChuteHertz => {
            let path = args
                .data
                .as_ref()
                .with_context(|| format!("{name} needs --data FILE (a LAMMPS data file)"))?;
            Some(super::read_data_file(path)?)
        }
        Problem::ShearCell => None,
    };
    let threads = args.threads;
    let result = super::with_threads(threads, move || -> anyhow::Result<serde_json::Value> {
        let mut sim = match (args.problem, &data) {
            (Problem::ChuteHooke, Some(d)) => problems::chute(d, false)?,
            (Problem::ChuteHertz, Some(d)) => problems::chute(d, true)?,
            _ => problems::shear_cell(0.04, 1.0, 1)?,
        };
        sim.setup()?;
        let rebuilds0 = sim.rebuild_count();
        let t0 = Instant::now();
        sim.run(args.steps)?;
        let wall = t0.elapsed().as_secs_f64();
        let n = sim.particles.len();
        Ok(serde_json::json!({
            "problem": name,
            "particles": n,
            "steps": args.steps,
            "threads": rayon::current_num_threads(),
            "time_step": sim.time_step(),
            "neighbor_rebuilds": sim.rebuild_count() - rebuilds0,
            "neighbor_pairs": sim.neighbor_pairs(),
            "contacts": sim.thermo().contacts,
            "wall_seconds": wall,
            "particle_steps_per_second": n as f64 * args.steps as f64 / wall,
        }))
    })??;
    println!("{}", serde_json::to_string(&result)?);
    Ok(())
}
