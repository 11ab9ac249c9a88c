//! `granflow relevance` run as a user runs it: the thesis's avalanche examples (Sec. 4.3).

use std::process::{Command, Output};

fn granflow(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_granflow")).args(args).output().expect("run granflow")
}

#[test]
fn thesis_avalanche_examples_and_outputs() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("rel");
    let o = granflow(&[
        "relevance",
        "--diameter",
        "0.001,0.05",
        "--velocity",
        "40",
        "--json",
        "--out",
        out.to_str().expect("utf-8 path"),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
    let depth = |i: usize| v[i]["flow_depth"].as_f64().expect("flow_depth");
    // Thesis Sec. 4.3 (Fig. 4.2b): 1 mm at 40 m/s ≈ 20 cm deep, 5 cm at 40 m/s ≈ 3 m; read off a
    // log plot of DEM data, against kinetic theory here (see relevance.rs): ±20 %.
    assert!((depth(0) - 0.2).abs() < 0.04, "{}", depth(0));
    assert!((depth(1) - 3.0).abs() < 0.6, "{}", depth(1));
    for f in ["relevance.csv", "relevance.json", "relevance.png", "relevance.svg"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let csv = std::fs::read_to_string(out.join("relevance.csv")).expect("csv");
    assert!(csv.starts_with("d,u_mean,H,shear_rate,gd,sigma_z,tau_xz,mu,I,inverse_savage,v_s,regime\n"));
}

#[test]
fn bad_velocity_names_the_flag() {
    let o = granflow(&["relevance", "--diameter", "0.05", "--velocity", "-3"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--velocity") && err.contains("(0, ∞)"), "{err}");
}
