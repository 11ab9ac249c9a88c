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
    /// The plane-shear cell itself (thesis Sec. 3.2, App. A.1) at Table 3.2 case C (d = 40 mm,
    /// σz = 984 Pa, bottom layer at 6.29 m/s, 912 spheres): generated, consolidated and ramped
    /// to the full velocity before the clock starts, then timed in the shearing phase with the
    /// servo of the top layer and the sampling included.
    PlaneShear,
    /// A dense packing of the thesis's angular clumps (App. A.4 template, 3 spheres each, the
    /// volume of a 5 mm sphere) on a floor, periodic in x and y, with gravity; `--clumps N`.
    Clumps,
    /// Not a DEM problem: this machine's memory bandwidth (a triad over working sets of each
    /// cache level and of memory) and peak floating-point rates (SSE2, AVX2, AVX-512), one
    /// thread, the ceilings of the roofline in docs/dem.md.
    Machine,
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
    /// Number of clumps of the `clumps` problem (default: the ring-shear size of thesis
    /// Sec. 3.3.2, 13,330 clumps ≈ 40,000 spheres).
    #[arg(long)]
    clumps: Option<usize>,
    /// Seed of the `clumps` packing.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Write the state the clock starts from as a LAMMPS data file (`atom_style hybrid sphere
    /// molecular`, SI units) for `bench/lammps/in.clumps` (`clumps` problem only).
    #[arg(long)]
    write_data: Option<PathBuf>,
}

/// The ring-shear size (thesis Sec. 3.3.2): 13,330 clumps of 3 spheres ≈ 40,000 spheres.
pub const RING_SHEAR_CLUMPS: usize = 13_330;

/// Runs `granflow dem bench`.
pub fn run(args: Args) -> anyhow::Result<()> {
    if args.steps == 0 {
        bail!("--steps must be at least 1");
    }
    if matches!(args.problem, Problem::Machine) {
        println!("{}", serde_json::to_string(&super::machine::run())?);
        return Ok(());
    }
    let name = match args.problem {
        Problem::ChuteHooke => "chute-hooke",
        Problem::ChuteHertz => "chute-hertz",
        Problem::ShearCell => "shear-cell",
        Problem::PlaneShear => "plane-shear",
        Problem::Clumps => "clumps",
        Problem::Machine => "machine",
    };
    let is_clumps = matches!(args.problem, Problem::Clumps);
    if !is_clumps && args.clumps.is_some() {
        bail!("--clumps belongs to the clumps problem, not {name}");
    }
    if !matches!(args.problem, Problem::Clumps | Problem::PlaneShear) && args.write_data.is_some() {
        bail!("--write-data belongs to the clumps and plane-shear problems, not {name}");
    }
    if matches!(args.problem, Problem::PlaneShear) {
        let result = super::with_threads(args.threads, move || plane_shear(&args))??;
        println!("{}", serde_json::to_string(&result)?);
        return Ok(());
    }
    let n_clumps = args.clumps.unwrap_or(RING_SHEAR_CLUMPS);
    if is_clumps && !(1..=problems::MAX_PACKING_CLUMPS).contains(&n_clumps) {
        bail!("--clumps {n_clumps} is out of range: 1 to {} clumps", problems::MAX_PACKING_CLUMPS);
    }
    let data = match args.problem {
        Problem::ChuteHooke | Problem::ChuteHertz => {
            let path = args
                .data
                .as_ref()
                .with_context(|| format!("{name} needs --data FILE (a LAMMPS data file)"))?;
            Some(super::read_data_file(path)?)
        }
        Problem::ShearCell | Problem::PlaneShear | Problem::Clumps | Problem::Machine => None,
    };
    let threads = args.threads;
    let result = super::with_threads(threads, move || -> anyhow::Result<serde_json::Value> {
        let mut sim = match (args.problem, &data) {
            (Problem::ChuteHooke, Some(d)) => problems::chute(d, false)?,
            (Problem::ChuteHertz, Some(d)) => problems::chute(d, true)?,
            (Problem::Clumps, _) => problems::clump_packing(n_clumps, args.seed)?,
            _ => problems::shear_cell(0.04, 1.0, 1)?,
        };
        sim.setup()?;
        if let Some(path) = &args.write_data {
            write_data(&sim, path)?;
        }
        let touching = clumps_in_contact(&sim);
        let rebuilds0 = sim.rebuild_count();
        let t0 = start_clock();
        sim.run(args.steps)?;
        let wall = t0.elapsed().as_secs_f64();
        let n = sim.particles.len();
        let nb = sim.bodies().len();
        let mut out = throughput(name, &sim, args.steps, rebuilds0, wall);
        extend(
            &mut out,
            serde_json::json!({
                "clumps": nb,
                "spheres": n,
                "clump_steps_per_second": nb as f64 * args.steps as f64 / wall,
                "clumps_in_contact_at_start": touching,
                "skin": sim.config().skin,
            }),
        );
        Ok(out)
    })??;
    println!("{}", serde_json::to_string(&result)?);
    Ok(())
}

/// Writes the state of `sim` as a LAMMPS data file (`--write-data`).
fn write_data(sim: &granflow_dem::Simulation, path: &std::path::Path) -> anyhow::Result<()> {
    let f = std::fs::File::create(path).with_context(|| format!("--write-data {}", path.display()))?;
    let mut out = std::io::BufWriter::new(f);
    granflow_dem::io::lammps_data::write_hybrid(sim, &mut out)
        .and_then(|()| std::io::Write::flush(&mut out).map_err(Into::into))
        .with_context(|| format!("--write-data {}", path.display()))
}

/// The `plane-shear` problem: Table 3.2 case C's cell run to its shearing phase, then `steps`
/// timed steps of the cell (engine step, servo, bottom layer, sampling). Besides the throughput
/// the JSON carries what `bench/lammps/in.plane-shear` needs to run the same state: Δt, the skin,
/// the bottom velocity and the load on the top layer per sphere (σ_a A_h / N, the constant force
/// granflow's servo wall holds to round-off with f_R = 1; `granflow_cells::servo`).
fn plane_shear(args: &Args) -> anyhow::Result<serde_json::Value> {
    use granflow_cells::driver::Phase;
    use granflow_cells::plane_shear::{PlaneShearCell, PlaneShearConfig};
    // Table 3.2 case C as examples/dem/table-3.2-C.toml gives it (d = 0.04 m, 984 Pa, 6.29 m/s).
    let mut config = PlaneShearConfig::new(0.04, 984.0, 6.29);
    config.cell.seed = args.seed;
    let mut cell = PlaneShearCell::new(config)?;
    while matches!(cell.phase(), Phase::Growth | Phase::Consolidation | Phase::Ramp) {
        cell.advance(1000)?;
    }
    if cell.phase() != Phase::Shearing {
        bail!("the plane-shear cell did not reach its shearing phase (phase {:?})", cell.phase());
    }
    if let Some(path) = &args.write_data {
        write_data(&cell.sim, path)?;
    }
    let sim = &cell.sim;
    let (lx, ly) = (sim.config().domain.lengths()[0], sim.config().domain.lengths()[1]);
    let top = sim.groups().iter().position(|g| g.name == "top").context("the cell has no top group")?;
    let top_spheres = sim.particles.group.iter().filter(|&&g| g as usize == top).count();
    let load_per_sphere = cell.config().control.sigma_z * lx * ly / top_spheres as f64;
    let (t0_sim, rebuilds0) = (sim.time(), sim.rebuild_count());
    let t0 = start_clock();
    cell.advance(args.steps)?;
    let wall = t0.elapsed().as_secs_f64();
    let sim = &cell.sim;
    let mut out = throughput("plane-shear", sim, args.steps, rebuilds0, wall);
    extend(
        &mut out,
        serde_json::json!({
            "simulated_seconds_per_wall_second": (sim.time() - t0_sim) / wall,
            "skin": sim.config().skin,
            "bottom_velocity": cell.config().shear.bottom_velocity,
            "top_load_per_sphere": load_per_sphere,
        }),
    );
    Ok(out)
}

/// The keys every problem reports: its name, size, step count, threads, Δt, list rebuilds,
/// pairs and contacts, the wall time of the timed steps, the throughput and the state
/// fingerprint.
fn throughput(
    problem: &str,
    sim: &granflow_dem::Simulation,
    steps: u64,
    rebuilds0: u64,
    wall: f64,
) -> serde_json::Value {
    let n = sim.particles.len();
    serde_json::json!({
        "problem": problem,
        "particles": n,
        "steps": steps,
        "threads": rayon::current_num_threads(),
        "time_step": sim.time_step(),
        "neighbor_rebuilds": sim.rebuild_count() - rebuilds0,
        "neighbor_pairs": sim.neighbor_pairs(),
        "contacts": sim.thermo().contacts,
        "wall_seconds": wall,
        "particle_steps_per_second": n as f64 * steps as f64 / wall,
        "state_fingerprint": format!("{:016x}", state_fingerprint(&sim.particles)),
        "passes": pass_report(sim, wall),
    })
}

/// Resets the pass clocks (`granflow_dem::passes`) and starts the wall clock of the timed steps.
fn start_clock() -> Instant {
    let _ = granflow_dem::passes::take();
    Instant::now()
}

/// The time and items of each pass since [`start_clock`] (engine built with the feature
/// `pass-timing`; `null` otherwise), with the operations and bytes per item where the step is
/// one of spheres only (no walls, no clumps: the costs of `passes::sphere_step_costs`).
fn pass_report(sim: &granflow_dem::Simulation, wall: f64) -> serde_json::Value {
    use granflow_dem::passes;
    let Some(totals) = passes::take() else {
        return serde_json::Value::Null;
    };
    let hertz = matches!(sim.config().contact, granflow_dem::ContactModel::HertzMindlin { .. });
    let costs = if sim.walls().is_empty() && sim.bodies().is_empty() {
        passes::sphere_step_costs(hertz)
    } else {
        Vec::new()
    };
    let timed: f64 = totals.iter().map(|t| t.seconds).sum();
    let rows: Vec<_> = totals
        .iter()
        .map(|t| {
            let cost = costs.iter().find(|c| c.pass == t.pass);
            serde_json::json!({
                "pass": t.pass.name(),
                "item": t.pass.item(),
                "seconds": t.seconds,
                "items": t.items,
                "cost_per_item": cost,
                "flops_per_item": cost.map(|c| c.operations.flops()),
            })
        })
        .collect();
    serde_json::json!({ "timed": rows, "untimed_seconds": wall - timed })
}

/// Adds the keys of the object `more` to the object `out`.
fn extend(out: &mut serde_json::Value, more: serde_json::Value) {
    if let (Some(o), serde_json::Value::Object(m)) = (out.as_object_mut(), more) {
        o.extend(m);
    }
}

/// Fraction of the clumps with at least one member touching another clump or a wall (before
/// the timed steps); 0 without clumps.
fn clumps_in_contact(sim: &granflow_dem::Simulation) -> f64 {
    let nb = sim.bodies().len();
    if nb == 0 {
        return 0.0;
    }
    let mut touching = vec![false; nb];
    for c in sim.contacts() {
        for k in [c.index_a, c.index_b] {
            if let Some(b) = sim.clump_of(k) {
                touching[b] = true;
            }
        }
    }
    for c in sim.wall_contacts() {
        if let Some(b) = sim.clump_of(c.index) {
            touching[b] = true;
        }
    }
    touching.iter().filter(|&&t| t).count() as f64 / nb as f64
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
