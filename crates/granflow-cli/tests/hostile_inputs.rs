//! Bad inputs and faults against the command-line tool, as a hostile but realistic user would
//! try them: each gives a clear error naming the key (non-zero exit), never a panic, a hang or a
//! result that could be mistaken for a valid one.

use std::path::Path;
use std::process::{Command, Output};

fn granflow(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_granflow")).args(args).output().expect("run granflow")
}

/// Runs granflow, which must fail without a panic; returns its stderr.
fn refused(args: &[&str]) -> String {
    let o = granflow(args);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(!o.status.success(), "accepted: granflow {}", args.join(" "));
    assert!(!err.contains("panicked"), "panic: {err}");
    err
}

fn example(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/dem").join(name).display().to_string()
}

/// Runs `dem run` on an example (its text edited by `edit`) with `--set` overrides (entries
/// starting with `--` are passed as flags); returns (success, stderr, out folder).
fn dem_run_edited(
    dir: &Path,
    name: &str,
    edit: impl Fn(String) -> String,
    sets: &[&str],
) -> (bool, String, std::path::PathBuf) {
    let n = std::fs::read_dir(dir).map(|d| d.count()).unwrap_or(0);
    let out = dir.join(format!("out-{n}"));
    let cfg = dir.join(format!("{n}-{name}"));
    std::fs::write(&cfg, edit(std::fs::read_to_string(example(name)).expect("example"))).expect("write");
    let cfg = cfg.display().to_string();
    let mut args = vec!["dem", "run", cfg.as_str(), "--out", out.to_str().expect("utf-8"), "--quiet"];
    for s in sets {
        if !s.starts_with("--") {
            args.push("--set");
        }
        args.push(s);
    }
    let o = granflow(&args);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(!err.contains("panicked"), "panic: {err}");
    (o.status.success(), err, out)
}

fn dem_run(dir: &Path, name: &str, sets: &[&str]) -> (bool, String, std::path::PathBuf) {
    dem_run_edited(dir, name, |t| t, sets)
}

/// The example with its safety factor replaced by an explicit time step.
fn explicit_step(dt: &'static str) -> impl Fn(String) -> String {
    move |t: String| t.replace("safety_factor = 0.25", &format!("time_step = {dt}"))
}

#[test]
fn an_explicit_time_step_above_the_critical_one_is_refused_naming_both() {
    let d = tempfile::tempdir().expect("tempdir");
    // The settling example at Δt = 1e-3 s: its overlaps reached 1e265 and it exited 0.
    for (name, dt) in [("settling-polydisperse.toml", "1e-3"), ("granular-gas.toml", "1e-4")] {
        let (ok, err, out) = dem_run_edited(d.path(), name, explicit_step(dt), &[]);
        assert!(!ok, "{name}: accepted");
        assert!(err.contains("run.time_step") && err.contains("critical time step"), "{name}: {err}");
        assert!(err.contains("--allow-large-time-step"), "{name}: {err}");
        assert!(!out.join("summary.json").exists());
        // Allowed explicitly (by the key or the flag), a warning names the ratio and the
        // blow-up is caught by the engine's health check instead.
        for allow in ["run.allow_large_time_step=true", "--allow-large-time-step"] {
            let (ok, err, out) = dem_run_edited(d.path(), name, explicit_step(dt), &[allow]);
            assert!(!ok, "{name}: a blown-up run exited 0");
            assert!(err.contains("warning: run.time_step") && err.contains("times the critical"), "{err}");
            assert!(err.contains("unstable run"), "{name}: {err}");
            assert!(!out.join("summary.json").exists());
        }
    }
}

#[test]
fn a_run_that_blows_up_stops_with_the_step_and_the_sphere() {
    let d = tempfile::tempdir().expect("tempdir");
    // Absurd initial velocities at the largest allowed safety factor: overlaps of 95 % of the
    // radius, 180 times the initial kinetic energy, and exit 0 before the health check.
    let (ok, err, out) =
        dem_run(d.path(), "granular-gas.toml", &["particles.velocity_scale=500", "run.safety_factor=1"]);
    assert!(!ok, "accepted");
    assert!(err.contains("unstable run") && err.contains("step") && err.contains("id"), "{err}");
    assert!(!out.join("summary.json").exists(), "a summary of a blown-up run was written");
}

#[test]
fn absurd_gravity_is_refused_naming_the_key() {
    let d = tempfile::tempdir().expect("tempdir");
    let (ok, err, _) = dem_run(d.path(), "granular-gas.toml", &["gravity=[0, 0, 1e308]"]);
    assert!(!ok);
    assert!(err.contains("gravity[2]") && err.contains("1000000"), "{err}");
}

#[test]
fn a_damaged_checkpoint_is_refused_naming_the_file() {
    let d = tempfile::tempdir().expect("tempdir");
    let (ok, err, out) = dem_run(d.path(), "granular-gas.toml", &["run.duration=0.001"]);
    assert!(ok, "{err}");
    let ck = out.join("checkpoint.bin");
    let mut bytes = std::fs::read(&ck).expect("checkpoint");
    let mid = bytes.len() / 2;
    bytes[mid] ^= 1;
    std::fs::write(&ck, &bytes).expect("write");
    let ex = example("granular-gas.toml");
    let o = granflow(&[
        "dem",
        "run",
        &ex,
        "--out",
        out.to_str().expect("utf-8"),
        "--resume",
        "--quiet",
        "--set",
        "run.duration=0.002",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("checksum mismatch") && err.contains("checkpoint.bin"), "{err}");
}

/// A minimal data-file config around `data` (a LAMMPS `atom_style sphere` text).
fn data_run(data: &str) -> (bool, String) {
    let d = tempfile::tempdir().expect("tempdir");
    std::fs::write(d.path().join("atoms.data"), data).expect("write");
    let cfg = d.path().join("c.toml");
    std::fs::write(
        &cfg,
        "[domain]\nlo = [0.0, 0.0, 0.0]\nhi = [1.0, 1.0, 1.0]\nperiodic = [true, true, true]\n\n\
         [[materials]]\ndensity = 2500.0\nyoungs_modulus = 6.0e10\npoisson_ratio = 0.23\nfriction = 0.3\nrestitution = 0.9\n\n\
         [particles]\nsource = \"data\"\npath = \"atoms.data\"\n\n[run]\nsteps = 10\n",
    )
    .expect("write");
    let out = d.path().join("out");
    let o = granflow(&[
        "dem",
        "run",
        cfg.to_str().expect("utf-8"),
        "--out",
        out.to_str().expect("utf-8"),
        "--quiet",
    ]);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(!err.contains("panicked") && !err.contains("memory allocation"), "{err}");
    (o.status.success(), err)
}

#[test]
fn sizes_and_ids_in_a_data_file_are_bounded_before_anything_is_allocated() {
    let body = "\n0 1 xlo xhi\n0 1 ylo yhi\n0 1 zlo zhi\n\nAtoms # sphere\n\n1 1 0.1 1000 0.5 0.5 0.5\n";
    for count in ["99999999999", "18446744073709551615"] {
        let (ok, err) = data_run(&format!("c\n\n{count} atoms\n1 atom types\n{body}"));
        assert!(!ok);
        assert!(err.contains(&format!("announces {count} atoms")), "{err}");
    }
    let big_id = "c\n\n1 atoms\n1 atom types\n\n0 1 xlo xhi\n0 1 ylo yhi\n0 1 zlo zhi\n\nAtoms # sphere\n\n4294967295 1 0.1 1000 0.5 0.5 0.5\n";
    let (ok, err) = data_run(big_id);
    assert!(!ok);
    assert!(err.contains("particle.id") && err.contains("67108864"), "{err}");
}

#[test]
fn counts_and_extents_that_cannot_be_meant_are_refused() {
    let d = tempfile::tempdir().expect("tempdir");
    // 10¹² spheres: refused before allocating, by the volume they would need.
    let (ok, err, _) = dem_run(
        d.path(),
        "granular-gas.toml",
        &["particles.classes=[{ diameter = 0.004, count = 1000000000000 }]"],
    );
    assert!(!ok);
    assert!(err.contains("insertion.classes"), "{err}");
    // A box 1e308 m long: no panic, a clear error or a run that ends (here: the spheres do not
    // touch, the insertion succeeds in a huge region binned coarsely).
    let (_, err, _) =
        dem_run(d.path(), "granular-gas.toml", &["domain.hi=[1e308, 0.1, 0.1]", "run.duration=1e-4"]);
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn framework_limits_its_total_rows_and_its_void_ratios() {
    let d = tempfile::tempdir().expect("tempdir");
    let out = d.path().join("fw");
    let run = |e: &str, gd: &str| {
        let o = granflow(&[
            "framework",
            "--model",
            "stress-coefficient",
            "--preset",
            "table-6.3",
            "--void-ratio",
            e,
            "--shear-velocity",
            gd,
            "--out",
            out.to_str().expect("utf-8"),
        ]);
        (o.status.success(), String::from_utf8_lossy(&o.stderr).into_owned())
    };
    let twenty = (1..=20).map(|k| format!("{k}")).collect::<Vec<_>>().join(",");
    let (ok, err) = run("0.7:1.7:1e-6", &twenty);
    assert!(!ok);
    assert!(err.contains("more than the 1000000"), "{err}");
    let (ok, err) = run("0.7:1.7:1e-300", "1");
    assert!(!ok);
    assert!(err.contains("points is more than") && !err.contains(" 0 points"), "{err}");
    let (ok, err) = run("0.7:1e308:1e307", "1");
    assert!(!ok);
    assert!(err.contains("valid range (0, 100]"), "{err}");
}

#[test]
fn more_threads_than_cores_are_refused() {
    let err = refused(&["dem", "bench", "shear-cell", "--steps", "1", "--threads", "2000"]);
    assert!(err.contains("--threads 2000") && err.contains("cores"), "{err}");
}

const TWO_ATOMS: &str = "c\n\n2 atoms\n2 atom types\n\n0 1 xlo xhi\n0 1 ylo yhi\n0 1 zlo zhi\n\nAtoms # sphere\n\n1 1 0.1 1000 0.2 0.5 0.5\n2 2 0.1 1000 0.7 0.5 0.5\n";

#[test]
fn data_files_with_atoms_the_config_cannot_place_are_refused() {
    let (ok, err) = data_run(&TWO_ATOMS.replace("2 2 0.1 1000 0.7", "2 3 0.1 1000 0.7"));
    assert!(!ok);
    assert!(err.contains("atom 2 has type 3") && err.contains("2 atom types"), "{err}");
    // The data-file config is periodic: an atom outside a closed box needs a closed axis.
    let d = tempfile::tempdir().expect("tempdir");
    std::fs::write(d.path().join("atoms.data"), TWO_ATOMS.replace("0.7 0.5 0.5", "1.7 0.5 0.5"))
        .expect("write");
    let cfg = d.path().join("c.toml");
    let text = "[domain]\nlo = [0.0, 0.0, 0.0]\nhi = [1.0, 1.0, 1.0]\nperiodic = [false, true, true]\n\n\
                [[materials]]\ndensity = 2500.0\nyoungs_modulus = 6.0e10\npoisson_ratio = 0.23\nfriction = 0.3\nrestitution = 0.9\n\n\
                [particles]\nsource = \"data\"\npath = \"atoms.data\"\nFIXED\n\n[run]\nsteps = 10\n";
    std::fs::write(&cfg, text.replace("FIXED", "")).expect("write");
    let run = |out: &str| {
        let o = granflow(&["dem", "run", cfg.to_str().expect("utf-8"), "--out", out, "--quiet"]);
        (o.status.success(), String::from_utf8_lossy(&o.stderr).into_owned())
    };
    let (ok, err) = run(d.path().join("o1").to_str().expect("utf-8"));
    assert!(!ok);
    assert!(err.contains("atom 2 lies outside the domain along axis 0"), "{err}");
    std::fs::write(d.path().join("atoms.data"), TWO_ATOMS).expect("write");
    std::fs::write(&cfg, text.replace("FIXED", "fixed_types = [99]")).expect("write");
    let (ok, err) = run(d.path().join("o2").to_str().expect("utf-8"));
    assert!(!ok);
    assert!(err.contains("particles.fixed_types") && err.contains("[1, 2]"), "{err}");
    // Errors name the config's own keys and its file.
    std::fs::write(&cfg, text.replace("FIXED", "").replace("poisson_ratio = 0.23", "poisson_ratio = 0.7"))
        .expect("write");
    let (ok, err) = run(d.path().join("o3").to_str().expect("utf-8"));
    assert!(!ok);
    assert!(err.contains("materials[0]") && err.contains("c.toml"), "{err}");
}

#[test]
fn no_particles_is_said_as_such() {
    let d = tempfile::tempdir().expect("tempdir");
    let (ok, err, _) =
        dem_run(d.path(), "granular-gas.toml", &["particles.classes=[{ diameter = 0.004, count = 0 }]"]);
    assert!(!ok);
    assert!(err.contains("no particles") && !err.contains("skin"), "{err}");
}

#[test]
fn mu_i_needs_mu_i_parameters_instead_of_borrowing_another_preset_s_name() {
    let err = refused(&[
        "state",
        "--model",
        "mu-i",
        "--preset",
        "table-6.1",
        "--void-ratio",
        "0.8",
        "--shear-velocity",
        "1",
    ]);
    assert!(err.contains("mu_i") && err.contains("table-6.1"), "{err}");
}

#[test]
fn an_output_folder_holding_a_run_is_refused_without_force_or_resume() {
    let d = tempfile::tempdir().expect("tempdir");
    let out = d.path().join("out");
    let ex = example("granular-gas.toml");
    let run = |extra: &[&str]| {
        let mut args = vec![
            "dem",
            "run",
            ex.as_str(),
            "--out",
            out.to_str().expect("utf-8"),
            "--quiet",
            "--set",
            "run.duration=5e-4",
        ];
        args.extend_from_slice(extra);
        let o = granflow(&args);
        (o.status.success(), String::from_utf8_lossy(&o.stderr).into_owned())
    };
    assert!(run(&[]).0);
    let (ok, err) = run(&["--set", "particles.seed=8"]);
    assert!(!ok);
    assert!(err.contains("already holds a `granflow dem run` run") && err.contains("--resume"), "{err}");
    let (ok, err) = run(&["--set", "particles.seed=8", "--force"]);
    assert!(ok, "{err}");
    // Another command's folder is never replaced.
    let o = granflow(&[
        "framework",
        "--model",
        "savage1982",
        "--preset",
        "table-6.1",
        "--void-ratio",
        "0.8",
        "--shear-velocity",
        "1",
        "--out",
        out.to_str().expect("utf-8"),
        "--force",
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("holds a run of `granflow dem run`"));
    assert!(out.join("checkpoint.bin").exists());
}

#[test]
fn a_measurement_region_that_cannot_exist_is_refused() {
    let d = tempfile::tempdir().expect("tempdir");
    let ex = example("table-3.2-C.toml");
    let err = refused(&[
        "dem",
        "plane-shear",
        &ex,
        "--out",
        d.path().join("ps").to_str().expect("utf-8"),
        "--quiet",
        "--set",
        "measure.region_margin=100",
    ]);
    assert!(err.contains("measure.region_margin") && err.contains("100"), "{err}");
}

#[test]
fn loops_over_time_have_an_end_the_config_cannot_remove() {
    let d = tempfile::tempdir().expect("tempdir");
    let ex = example("table-3.2-C.toml");
    let ps = |name: &str, set: &str| {
        let o = granflow(&[
            "dem",
            "plane-shear",
            &ex,
            "--out",
            d.path().join(name).to_str().expect("utf-8"),
            "--quiet",
            "--set",
            set,
        ]);
        (o.status.success(), String::from_utf8_lossy(&o.stderr).into_owned())
    };
    // A huge sample_every once disabled max_shear_time: no record ever completed.
    let (ok, err) = ps("a", "measure.sample_every=1000000000000");
    assert!(!ok);
    assert!(err.contains("measure.sample_every") && err.contains("record"), "{err}");
    let (ok, err) = ps("a2", "measure.sample_every=10000000");
    assert!(!ok);
    assert!(err.contains("shear.min_average_time") && err.contains("records"), "{err}");
    let (ok, err) = ps("b", "procedure.time_step=1e-30");
    assert!(!ok);
    assert!(err.contains("shear.max_shear_time") && err.contains("steps"), "{err}");
    // The incline solver: a node count it cannot solve, a tolerance that means nothing.
    let inc = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/incline/table-6.5.toml");
    for (set, key) in
        [("geometry.nodes=100000", "geometry.nodes"), ("solver.tolerance=1e308", "solver.tolerance")]
    {
        let o = granflow(&[
            "incline",
            inc.to_str().expect("utf-8"),
            "--out",
            d.path().join(key).to_str().expect("utf-8"),
            "--set",
            set,
        ]);
        assert!(!o.status.success(), "{set} accepted");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(key), "{set}: {err}");
    }
}

/// `kill -9` at several moments of a run, then `--resume` (or a fresh start when no checkpoint
/// was written yet): the finished run's thermo.csv and final state equal an uninterrupted run's
/// byte for byte. Where each kill lands depends on the machine's speed; the guarantee holds at
/// any point, so the test cannot fail spuriously.
#[test]
fn kill_9_at_any_moment_and_resume_gives_the_uninterrupted_run() {
    let d = tempfile::tempdir().expect("tempdir");
    let ex = example("granular-gas.toml");
    let sets = ["run.duration=0.003", "output.checkpoint_every=50", "output.thermo_every=50"];
    let args = |out: &Path, extra: &[&str]| -> Vec<String> {
        let mut a: Vec<String> =
            ["dem", "run", ex.as_str(), "--out", out.to_str().expect("utf-8"), "--quiet", "--threads", "1"]
                .iter()
                .map(|s| s.to_string())
                .collect();
        for s in sets {
            a.push("--set".into());
            a.push(s.into());
        }
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    let reference = d.path().join("reference");
    let t0 = std::time::Instant::now();
    let o = Command::new(env!("CARGO_BIN_EXE_granflow")).args(args(&reference, &[])).output().expect("run");
    let wall = t0.elapsed();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let final_state = |dir: &Path| -> serde_json::Value {
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).expect("summary"))
                .expect("json");
        s["final"].clone()
    };
    let thermo = std::fs::read(reference.join("thermo.csv")).expect("thermo");
    // Kills spread over the reference run's wall time (start-up, first checkpoints, the end).
    for (k, fraction) in [0.1, 0.3, 0.5, 0.7, 0.9].into_iter().enumerate() {
        let delay = wall.mul_f64(fraction);
        let out = d.path().join(format!("killed-{k}"));
        let mut child =
            Command::new(env!("CARGO_BIN_EXE_granflow")).args(args(&out, &[])).spawn().expect("spawn");
        std::thread::sleep(delay);
        let _ = child.kill(); // SIGKILL; harmless if the run has already finished
        let _ = child.wait();
        let again = if out.join("checkpoint.bin").exists() { "--resume" } else { "--force" };
        let finished = out.join("summary.json").exists();
        eprintln!(
            "kill {k} after {delay:?}: {again}{}",
            if finished { " (the run had finished)" } else { "" }
        );
        let o =
            Command::new(env!("CARGO_BIN_EXE_granflow")).args(args(&out, &[again])).output().expect("rerun");
        assert!(o.status.success(), "kill {k} then {again}: {}", String::from_utf8_lossy(&o.stderr));
        assert_eq!(
            std::fs::read(out.join("thermo.csv")).expect("thermo"),
            thermo,
            "kill {k}: thermo.csv differs"
        );
        assert_eq!(final_state(&out), final_state(&reference), "kill {k}: final state differs");
    }
}

#[test]
fn a_plane_shear_time_step_above_the_critical_one_and_absurd_materials_are_refused() {
    let d = tempfile::tempdir().expect("tempdir");
    let ex = example("table-3.2-C.toml");
    let out = |name: &str| d.path().join(name).display().to_string();
    let err = refused(&[
        "dem",
        "plane-shear",
        &ex,
        "--out",
        &out("a"),
        "--quiet",
        "--set",
        "procedure.time_step=1e-3",
    ]);
    assert!(err.contains("procedure.time_step") && err.contains("critical time step"), "{err}");
    // Allowed by the flag: a warning with the ratio to the grown packing's critical step, then
    // the blow-up stops the run.
    let err = refused(&[
        "dem",
        "plane-shear",
        &ex,
        "--out",
        &out("a2"),
        "--quiet",
        "--allow-large-time-step",
        "--set",
        "procedure.time_step=1e-3",
    ]);
    assert!(err.contains("warning: procedure.time_step = 1e-3 s is 19.21 times"), "{err}");
    assert!(!Path::new(&out("a2")).join("summary.json").exists());
    let err = refused(&[
        "dem",
        "plane-shear",
        &ex,
        "--out",
        &out("b"),
        "--quiet",
        "--set",
        "material={ density = 1e308, youngs_modulus = 3.25e9, poisson_ratio = 0.34, friction = 0.6, restitution = 0.75 }",
    ]);
    assert!(err.contains("density") && err.contains("1000000"), "{err}");
    let gas = example("granular-gas.toml");
    let err = refused(&[
        "dem",
        "run",
        &gas,
        "--out",
        &out("c"),
        "--quiet",
        "--set",
        "materials=[{ density = 2500.0, youngs_modulus = 1e308, poisson_ratio = 0.23, friction = 0.3, restitution = 0.9 }]",
    ]);
    assert!(err.contains("materials[0].youngs_modulus"), "{err}");
}

#[test]
fn the_chute_refuses_absurd_numbers_naming_the_key() {
    let d = tempfile::tempdir().expect("tempdir");
    let ex = example("chute/table-6.5.toml");
    for (i, (set, key)) in [
        ("flow.angle_deg=1e308", "flow.angle_deg"),
        ("cell.particles=4294967296", "cell.particles"),
        ("cell.height=1e308", "cell.height"),
        ("measure.max_flow_time=1e308", "measure.max_flow_time"),
        ("procedure.time_step=1e-3", "procedure.time_step"),
    ]
    .into_iter()
    .enumerate()
    {
        let out = d.path().join(format!("o{i}")).display().to_string();
        let err = refused(&["dem", "chute", &ex, "--out", &out, "--quiet", "--set", set]);
        assert!(err.contains(key), "{set}: {err}");
        assert!(!Path::new(&out).join("summary.json").exists());
    }
}

#[test]
fn the_ring_shear_cell_refuses_absurd_numbers_naming_the_key() {
    let d = tempfile::tempdir().expect("tempdir");
    let ex = example("ring-shear/table-3.3-1.toml");
    for (i, (set, key)) in [
        ("shear.angular_velocity=1e308", "shear.angular_velocity"),
        ("shear.angular_velocity=0", "shear.angular_velocity"),
        ("cell.particles=4294967296", "cell.particles"),
        ("cell.outer_radius=1e308", "cell.outer_radius"),
        ("cell.inner_radius=-1", "cell.inner_radius"),
        ("cell.height=1e308", "cell.height"),
        ("control.servo_coefficient=1e9", "control.servo_coefficient"),
        ("control.sigma_z=nan", "control.sigma_z"),
        ("shear.max_shear_time=1e308", "shear.max_shear_time"),
        ("measure.radial_bins=0", "measure.radial_bins"),
        ("cell.sigma=1", "sigma"),
    ]
    .into_iter()
    .enumerate()
    {
        let out = d.path().join(format!("o{i}")).display().to_string();
        let err = refused(&["dem", "ring-shear", &ex, "--out", &out, "--quiet", "--set", set]);
        assert!(err.contains(key), "{set}: {err}");
        assert!(!Path::new(&out).join("summary.json").exists());
    }
}
