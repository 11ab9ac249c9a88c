//! `granflow dem bench` run as a user runs it: its JSON line, and its state fingerprint as the
//! check that the thread count does not change the numbers (docs/dem.md, "Threads and
//! determinism").
//!
//! The shear-cell problem has 912 spheres, fewer than one force-pass chunk (2048 spheres,
//! docs/dem.md), so this checks that `--threads` reaches the engine and the fingerprint, not the
//! chunked force sums; those are checked with three chunks and contacts across their borders by
//! granflow-dem's `tests/restart.rs` (`same_seed_same_numbers_for_one_and_two_threads`).

use std::process::Command;

fn bench(steps: &str, threads: &str) -> serde_json::Value {
    let o = Command::new(env!("CARGO_BIN_EXE_granflow"))
        .args(["dem", "bench", "shear-cell", "--steps", steps, "--threads", threads])
        .output()
        .expect("run granflow");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).expect("one JSON line")
}

#[test]
fn fingerprint_is_the_same_for_one_and_two_threads_and_changes_with_the_run() {
    let one = bench("300", "1");
    let two = bench("300", "2");
    let longer = bench("301", "1");
    let fp = |v: &serde_json::Value| v["state_fingerprint"].as_str().expect("state_fingerprint").to_owned();
    assert_eq!(fp(&one).len(), 16);
    assert!(fp(&one).chars().all(|c| c.is_ascii_hexdigit()));
    assert_eq!(fp(&one), fp(&two), "thread count changed the final state");
    assert_ne!(fp(&one), fp(&longer), "one more step must change the state");
    assert_eq!(one["particles"], 912);
    assert_eq!(one["steps"], 300);
    assert_eq!(two["threads"], 2);
    assert!(one["particle_steps_per_second"].as_f64().expect("throughput") > 0.0);
}

#[test]
fn chute_without_data_names_the_flag() {
    let o = Command::new(env!("CARGO_BIN_EXE_granflow"))
        .args(["dem", "bench", "chute-hertz"])
        .output()
        .expect("run granflow");
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--data"));
}

/// The plane-shear problem writes the state its clock starts from for LAMMPS: three atom types
/// (flowing, bottom layer, top layer: 750 + 81 + 81 spheres), every sphere inside the box, and
/// the load per top sphere σ_a A_h / 81 = 984 Pa · (9 · 0.04 m)² / 81 = 1.5744 N.
#[test]
fn plane_shear_writes_a_lammps_state_with_its_layers_as_types() {
    let data = std::env::temp_dir().join(format!("granflow-bench-plane-{}.data", std::process::id()));
    let o = Command::new(env!("CARGO_BIN_EXE_granflow"))
        .args(["dem", "bench", "plane-shear", "--steps", "20", "--write-data"])
        .arg(&data)
        .output()
        .expect("run granflow");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON line");
    assert_eq!(j["particles"], 912);
    assert!((j["top_load_per_sphere"].as_f64().unwrap() - 1.5744).abs() < 1e-12);
    let text = std::fs::read_to_string(&data).expect("data file");
    std::fs::remove_file(&data).ok();
    let file = granflow_dem::io::lammps_data::read(text.as_bytes()).expect("readable");
    assert_eq!(file.atom_types, 3);
    let count = |t: u32| file.atoms.iter().filter(|a| a.atom_type == t).count();
    assert_eq!((count(1), count(2), count(3)), (750, 81, 81));
    for a in &file.atoms {
        let r = 0.5 * a.diameter;
        assert!(a.position[2] - r >= file.lo[2] - 1e-12 && a.position[2] + r <= file.hi[2] + 1e-12, "{a:?}");
    }
}
