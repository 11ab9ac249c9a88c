//! `granflow dem run CONFIG.toml --out DIR`: a DEM box from a TOML config.
//!
//! Writes `DIR/thermo.csv` (one row every `output.thermo_every` steps), particle snapshots
//! (`DIR/vtk/particles_STEP.vtk`, `DIR/dump/particles_STEP.lammpstrj`), contact dumps
//! (`DIR/contacts/contacts_STEP.lammpstrj`), `DIR/checkpoint.bin` every
//! `output.checkpoint_every` steps and `DIR/summary.json` at the end — every file atomically.
//! `--resume` continues from `DIR/checkpoint.bin` bit-identically (the physics comes from the
//! checkpoint; the `[run]` and `[output]` sections of the config may be changed, e.g. to extend
//! the run). See docs/dem.md for every key.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, bail};
use granflow_dem::{Simulation, checkpoint, io};
use serde::{Deserialize, Serialize};

use crate::output::{Reuse, atomic_write, create_out_dir, prepare_out_dir, write_json};
use crate::settings::{SetArgs, read_config};
use granflow_dem::config::{ParticleSource, RunConfig};

/// Flags of `granflow dem run`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The TOML config (see docs/dem.md).
    config: PathBuf,
    /// Output folder (created if needed).
    #[arg(long)]
    out: PathBuf,
    /// Continue from OUT/checkpoint.bin.
    #[arg(long)]
    resume: bool,
    /// Worker threads (0 = all cores); overrides `run.threads`.
    #[arg(long)]
    threads: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// `--set KEY=VALUE` overrides of config keys (e.g. `--set run.steps=2000`,
    /// `--set particles.seed=7`).
    #[command(flatten)]
    set: SetArgs,
    /// Replace the earlier `dem run` in the output folder (its files only).
    #[arg(long)]
    force: bool,
    /// Accept an explicit `run.time_step` above the critical one (with a warning naming the
    /// ratio); the same as `--set run.allow_large_time_step=true`.
    #[arg(long)]
    allow_large_time_step: bool,
}

/// What `dem run` writes into its output folder (what `--force` removes).
const DEM_RUN_OUTPUTS: &[&str] = &["thermo.csv", "summary.json", "checkpoint.bin", "vtk", "dump", "contacts"];

/// Builds the simulation of a `dem run` config, reading its data file if it names one
/// (relative to `base`, the config's folder).
pub fn build(cfg: &RunConfig, base: &Path) -> anyhow::Result<Simulation> {
    let data = match &cfg.particles {
        ParticleSource::Data { path, .. } => Some(super::read_data_file(&base.join(path))?),
        ParticleSource::Random { .. } => None,
    };
    Ok(cfg.build(data.as_ref())?)
}

/// Thermo rows kept across restarts (they travel in the checkpoint's caller blob).
#[derive(Debug, Default, Serialize, Deserialize)]
struct Progress {
    rows: Vec<Vec<f64>>,
}

fn thermo_header(nwalls: usize) -> Vec<String> {
    let mut h: Vec<String> = [
        "step",
        "time",
        "kinetic_energy",
        "rotational_energy",
        "contacts",
        "sliding_contacts",
        "wall_contacts",
        "max_relative_overlap",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for w in 0..nwalls {
        for c in ["fx", "fy", "fz"] {
            h.push(format!("wall{w}_{c}"));
        }
    }
    h
}

fn thermo_row(sim: &Simulation) -> Vec<f64> {
    let t = sim.thermo();
    let mut r = vec![
        t.step as f64,
        t.time,
        t.kinetic_energy,
        t.rotational_energy,
        t.contacts as f64,
        t.sliding_contacts as f64,
        t.wall_contacts as f64,
        t.max_relative_overlap,
    ];
    for w in 0..sim.walls().len() {
        r.extend(sim.wall_load(w).force);
    }
    r
}

fn save_thermo(out: &Path, sim: &Simulation, prog: &Progress) -> anyhow::Result<()> {
    let mut t = crate::output::CsvTable::new(thermo_header(sim.walls().len()))?;
    for r in &prog.rows {
        t.row(r.iter().map(|x| format!("{x}")))?;
    }
    t.save(&out.join("thermo.csv"))
}

fn snapshot(
    dir: &Path,
    sub: &str,
    name: String,
    f: impl FnOnce(&mut Vec<u8>) -> std::io::Result<()>,
) -> anyhow::Result<()> {
    let d = dir.join(sub);
    create_out_dir(&d)?;
    let mut buf = Vec::new();
    f(&mut buf).context("formatting snapshot")?;
    atomic_write(&d.join(name), &buf)
}

/// Runs `granflow dem run`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut cfg: RunConfig = read_config(&args.config, &args.set.set)?;
    cfg.run.allow_large_time_step |= args.allow_large_time_step;
    let base = args.config.parent().map(Path::to_path_buf).unwrap_or_default();
    prepare_out_dir(&args.out, "dem run", DEM_RUN_OUTPUTS, Reuse::from_flags(args.resume, args.force)?)?;
    let threads = args.threads.unwrap_or(cfg.run.threads);
    let out = args.out.clone();
    let resume = args.resume;
    let quiet = args.quiet;
    let shown = args.config.display().to_string();
    super::with_threads(threads, move || run_in_pool(&cfg, &base, &out, resume, quiet))?
        .with_context(|| shown)
}

fn run_in_pool(cfg: &RunConfig, base: &Path, out: &Path, resume: bool, quiet: bool) -> anyhow::Result<()> {
    let ck_path = out.join("checkpoint.bin");
    let (mut sim, mut prog) = if resume {
        let bytes =
            std::fs::read(&ck_path).with_context(|| format!("--resume: reading {}", ck_path.display()))?;
        let (sim, user) =
            checkpoint::from_bytes(&bytes).with_context(|| format!("--resume: {}", ck_path.display()))?;
        let prog: Progress =
            postcard::from_bytes(&user).context("decoding the thermo rows of the checkpoint")?;
        (sim, prog)
    } else {
        let sim = build(cfg, base)?;
        super::warn_above_critical(sim.time_step(), sim.critical_time_step(), "run.time_step");
        (sim, Progress::default())
    };
    let dt = sim.time_step();
    let total = match (cfg.run.steps, cfg.run.duration) {
        (Some(n), None) => n,
        (None, Some(t)) if t > 0.0 && t.is_finite() => (t / dt).ceil() as u64,
        (None, Some(t)) => bail!("run.duration = {t} must be a positive number of seconds"),
        _ => bail!("run: give exactly one of `steps` and `duration`"),
    };
    if total > granflow_dem::config::MAX_RUN_STEPS {
        bail!(
            "run: {total} steps (run.steps, or run.duration / the time step {dt} s) is more than the {} a run may take",
            granflow_dem::config::MAX_RUN_STEPS
        );
    }
    let o = &cfg.output;
    let every = |n: u64, step: u64| n > 0 && step.is_multiple_of(n);
    let write_outputs = |sim: &Simulation, prog: &mut Progress| -> anyhow::Result<()> {
        let step = sim.step_count();
        if every(o.thermo_every, step) && prog.rows.last().is_none_or(|r| r[0] < step as f64) {
            prog.rows.push(thermo_row(sim));
        }
        if every(o.vtk_every, step) {
            snapshot(out, "vtk", format!("particles_{step:010}.vtk"), |b| io::vtk::write_particles(b, sim))?;
        }
        if every(o.dump_every, step) {
            snapshot(out, "dump", format!("particles_{step:010}.lammpstrj"), |b| {
                io::dump::write_particles(b, sim)
            })?;
        }
        if every(o.contacts_every, step) {
            snapshot(out, "contacts", format!("contacts_{step:010}.lammpstrj"), |b| {
                io::dump::write_contacts(b, sim)
            })?;
        }
        Ok(())
    };
    sim.setup()?;
    if sim.step_count() == 0 {
        write_outputs(&sim, &mut prog)?;
    }
    let bar = if quiet {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new(total);
        b.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} steps  t = {msg}  ETA {eta}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b.set_position(sim.step_count().min(total));
        b
    };
    let t0 = Instant::now();
    let start_step = sim.step_count();
    while sim.step_count() < total {
        sim.step()?;
        write_outputs(&sim, &mut prog)?;
        let step = sim.step_count();
        if every(o.checkpoint_every, step) {
            // A blown-up state never replaces the last good checkpoint.
            sim.check_health()?;
            save_checkpoint(out, &sim, &prog)?;
        }
        if step.is_multiple_of(100) || step == total {
            bar.set_position(step);
            bar.set_message(format!("{:.6e} s", sim.time()));
        }
    }
    bar.finish_and_clear();
    let wall = t0.elapsed().as_secs_f64();
    // A run shorter than the engine's check interval is checked here: no summary of a blown-up
    // state is written.
    sim.check_health()?;
    save_checkpoint(out, &sim, &prog)?;
    let th = sim.thermo();
    let steps_run = sim.step_count() - start_step;
    write_json(
        &out.join("summary.json"),
        &serde_json::json!({
            "particles": sim.particles.len(),
            "steps": sim.step_count(),
            "steps_this_run": steps_run,
            "time_step": dt,
            "simulated_time": sim.time(),
            "wall_seconds": wall,
            "particle_steps_per_second": if wall > 0.0 { sim.particles.len() as f64 * steps_run as f64 / wall } else { 0.0 },
            "threads": rayon::current_num_threads(),
            "neighbor_rebuilds": sim.rebuild_count(),
            "final": th,
        }),
    )?;
    Ok(())
}

fn save_checkpoint(out: &Path, sim: &Simulation, prog: &Progress) -> anyhow::Result<()> {
    let user = postcard::to_allocvec(prog).context("encoding thermo rows")?;
    let bytes = checkpoint::to_bytes(sim, &user)?;
    atomic_write(&out.join("checkpoint.bin"), &bytes)?;
    save_thermo(out, sim, prog)
}

#[cfg(test)]
mod tests {
    use super::*;

    const CFG: &str = r#"
gravity = [0.0, 0.0, -9.81]
[domain]
lo = [0.0, 0.0, 0.0]
hi = [0.2, 0.2, 0.3]
periodic = [true, true, false]

[[materials]]
density = 1095.0
youngs_modulus = 1e7
poisson_ratio = 0.34
friction = 0.6
restitution = 0.75

[contact]
law = "hertz-mindlin"
damping = "calibrated"

[[walls]]
point = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
friction = 0.3

[particles]
source = "random"
seed = 3
classes = [{ diameter = 0.02, count = 150 }, { diameter = 0.03, count = 30 }]
velocity_scale = 0.5

[run]
steps = 600
safety_factor = 0.25

[output]
thermo_every = 50
dump_every = 300
vtk_every = 300
contacts_every = 300
checkpoint_every = 300
"#;

    fn run_cfg(dir: &Path, text: &str, resume: bool) {
        let cfg_path = dir.join("c.toml");
        std::fs::write(&cfg_path, text).expect("write config");
        run(Args {
            config: cfg_path,
            out: dir.join("out"),
            resume,
            threads: Some(1),
            quiet: true,
            set: SetArgs::default(),
            force: false,
            allow_large_time_step: false,
        })
        .expect("run");
    }

    #[test]
    fn run_writes_outputs_and_resume_is_bit_identical() {
        let a = tempfile::tempdir().expect("tempdir");
        run_cfg(a.path(), CFG, false);
        let out = a.path().join("out");
        for f in ["thermo.csv", "summary.json", "checkpoint.bin", "vtk/particles_0000000600.vtk"] {
            assert!(out.join(f).exists(), "{f} missing");
        }
        let thermo = std::fs::read_to_string(out.join("thermo.csv")).expect("thermo");
        assert_eq!(thermo.lines().count(), 1 + 13, "{thermo}");
        // Interrupted run: stop at 300, resume to 600.
        let b = tempfile::tempdir().expect("tempdir");
        run_cfg(b.path(), &CFG.replace("steps = 600", "steps = 300"), false);
        run_cfg(b.path(), CFG, true);
        let out_b = b.path().join("out");
        for f in
            ["dump/particles_0000000600.lammpstrj", "contacts/contacts_0000000600.lammpstrj", "thermo.csv"]
        {
            let x = std::fs::read(out.join(f)).expect("a");
            let y = std::fs::read(out_b.join(f)).expect("b");
            assert!(x == y, "{f} differs after resume");
        }
    }

    /// Every shipped example parses; those that need no external file also build.
    #[test]
    fn shipped_examples_parse_and_build() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/dem");
        let mut n = 0;
        for e in std::fs::read_dir(&dir).expect("examples/dem") {
            let p = e.expect("entry").path();
            if p.extension().is_none_or(|x| x != "toml") {
                continue;
            }
            let Ok(cfg) = read_config::<RunConfig>(&p, &[]) else {
                // Configs of other commands (plane-shear) live here too.
                continue;
            };
            n += 1;
            if matches!(cfg.particles, ParticleSource::Random { .. }) {
                let sim = build(&cfg, &dir).unwrap_or_else(|e| panic!("{}: {e:#}", p.display()));
                assert!(!sim.particles.is_empty());
            }
        }
        assert!(n >= 3, "expected the shipped `dem run` examples, found {n}");
    }

    #[test]
    fn unknown_key_is_named() {
        let d = tempfile::tempdir().expect("tempdir");
        let p = d.path().join("c.toml");
        std::fs::write(&p, CFG.replace("seed = 3", "seed = 3\nsede = 4")).expect("write");
        let e = read_config::<RunConfig>(&p, &[]).expect_err("must fail");
        assert!(format!("{e}").contains("sede"), "{e}");
    }
}
