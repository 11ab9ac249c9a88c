//! Bad inputs and faults against the command-line tool, as a hostile but realistic user would
//! try them: each gives a clear error naming the key (non-zero exit), never a panic, a hang or a
//! result that could be mistaken for a valid one.

use std::path::Path;
use std::process::{Command, Output};

fn granflow(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_granflow")).args(args).output().expect("run granflow")
}

fn example(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/dem").join(name).display().to_string()
}

/// Runs `dem run` on an example (its text edited by `edit`) with `--set` overrides; returns
/// (success, stderr, out folder).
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
        args.push("--set");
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
        assert!(!out.join("summary.json").exists());
        // Allowed explicitly, the blow-up is caught by the engine's health check instead.
        let (ok, err, out) =
            dem_run_edited(d.path(), name, explicit_step(dt), &["run.allow_large_time_step=true"]);
        assert!(!ok, "{name}: a blown-up run exited 0");
        assert!(err.contains("unstable run"), "{name}: {err}");
        assert!(!out.join("summary.json").exists());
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
    let o = granflow(&["dem", "bench", "shear-cell", "--steps", "1", "--threads", "2000"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--threads 2000") && err.contains("cores"), "{err}");
}
