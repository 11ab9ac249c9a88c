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
