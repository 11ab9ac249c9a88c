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
    /// LAMMPS data file for the chute problems (gzip accepted): LAMMPS's bench/data.chute,
    /// which granflow does not ship (its licence is LAMMPS's GPL).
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
            "state_fingerprint": format!("{:016x}", state_fingerprint(&sim.particles)),
        }))
    })??;
    println!("{}", serde_json::to_string(&result)?);
    Ok(())
}

/// FNV-1a (Fowler, Noll, Vo) 64-bit hash over the ids and the bits of every position,
/// velocity, spin, force and torque, in id order: two runs with equal fingerprints ended in
/// the same state bit for bit (up to a 2⁻⁶⁴ chance), which is how engine changes meant to keep
/// the numbers are checked, and how the thread-count independence can be seen from the CLI.
fn state_fingerprint(p: &granflow_dem::particles::Particles) -> u64 {
    let mut order: Vec<usize> = (0..p.len()).collect();
    order.sort_by_key(|&k| p.id[k]);
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |x: u64| {
        for byte in x.to_le_bytes() {
            h ^= byte as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    for k in order {
        eat(p.id[k] as u64);
        for v in [p.position[k], p.velocity[k], p.spin[k], p.force[k], p.torque[k]] {
            for c in v {
                eat(c.to_bits());
            }
        }
    }
    h
}
