//! `granflow incline --compare` run as a user runs it: the model's own profile, perturbed, as the
//! "measured" file; comparison.json must report exactly the perturbation.

use std::path::Path;
use std::process::{Command, Output};

fn granflow(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_granflow")).args(args).output().expect("run granflow")
}

fn example() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/incline/table-6.5.toml")
        .to_str()
        .expect("utf-8 path")
        .to_string()
}

fn read_json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).expect("JSON")
}

fn num(v: &serde_json::Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or_else(|| panic!("`{key}` is not a number in {v}"))
}

/// Writes the "measured" file: Z, v_s, T_hat as the model has them, u_hat + 0.05, u_hat_err 0.05.
fn perturbed_profile(profile_csv: &Path, measured: &Path) {
    let mut rdr = csv::Reader::from_path(profile_csv).expect("profile.csv");
    let header = rdr.headers().expect("header").clone();
    let col = |name: &str| header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no {name}"));
    let (z, v, u, t) = (col("Z"), col("v_s"), col("u_hat"), col("T_hat"));
    let mut text = String::from("Z,v_s,u_hat,T_hat,u_hat_err\n");
    for rec in rdr.records() {
        let rec = rec.expect("row");
        let u_hat: f64 = rec[u].parse().expect("u_hat");
        text.push_str(&format!("{},{},{},{},0.05\n", &rec[z], &rec[v], u_hat + 0.05, &rec[t]));
    }
    std::fs::write(measured, text).expect("write measured.csv");
}

#[test]
fn incline_compare_reports_a_known_perturbation() {
    let dir = tempfile::tempdir().expect("tempdir");
    let config = example();
    let first = dir.path().join("first");
    let o = granflow(&["incline", &config, "--out", first.to_str().expect("utf-8")]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!first.join("comparison.json").exists(), "no --compare, no comparison.json");
    let measured = dir.path().join("measured.csv");
    perturbed_profile(&first.join("profile.csv"), &measured);

    let out = dir.path().join("out");
    let measured_arg = measured.to_str().expect("utf-8");
    let o = granflow(&["incline", &config, "--out", out.to_str().expect("utf-8"), "--compare", measured_arg]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("RMS(model − measured)") && stdout.contains("u_hat"), "{stdout}");
    let c = read_json(&out.join("comparison.json"));
    assert_eq!(c["measured"], measured_arg);

    let u = &c["u_hat"];
    assert_eq!(u["points"], 19);
    assert_eq!(u["skipped"], 0);
    assert!((num(u, "rms_difference") - 0.05).abs() < 1e-9, "{u}");
    assert!((num(u, "max_abs_difference") - 0.05).abs() < 1e-9, "{u}");
    assert!((num(u, "mean_difference") + 0.05).abs() < 1e-9, "{u}");
    assert!((num(u, "rms_difference_over_error") - 1.0).abs() < 1e-9, "{u}");
    assert_eq!(u["points_with_error"], 19);
    assert!((num(u, "share_within_two_errors") - 1.0).abs() < 1e-12, "{u}");
    let z_max = num(u, "z_of_max_abs_difference");
    assert!((0.0..=1.0).contains(&z_max), "{z_max}");

    // v_s and T̂ are the model's own values (shortest round-trip text): no difference at all.
    for key in ["v_s", "T_hat"] {
        let q = &c[key];
        assert_eq!(q["points"], 19, "{key}");
        assert_eq!(num(q, "max_abs_difference"), 0.0, "{key}: {q}");
        assert_eq!(num(q, "rms_difference"), 0.0, "{key}: {q}");
        assert!(q.get("rms_difference_over_error").is_none(), "{key}: no error column, no key");
    }

    let s = read_json(&out.join("summary.json"));
    let slip = &c["slip_velocity_hat"];
    assert_eq!(num(slip, "model"), num(&s, "slip_velocity_hat"));
    assert_eq!(num(slip, "measured_z"), 0.0);
    assert!((num(slip, "difference") + 0.05).abs() < 1e-9, "{slip}");
    let surface = &c["surface_velocity_hat"];
    assert_eq!(num(surface, "model"), num(&s, "surface_velocity_hat"));
    assert!((num(surface, "measured_z") - 1.0).abs() < 1e-12, "{surface}");
    assert!((num(surface, "difference") + 0.05).abs() < 1e-9, "{surface}");
    assert_eq!(c["not_compared"], serde_json::json!([]));

    // An unconverged rerun into the same folder (--force) leaves no stale comparison.json.
    let o = granflow(&[
        "incline",
        &config,
        "--out",
        out.to_str().expect("utf-8"),
        "--compare",
        measured_arg,
        "--force",
        "--set",
        "solver.max_iterations=1",
        "--set",
        "solver.continuation=false",
    ]);
    assert!(!o.status.success(), "one iteration should not converge");
    assert!(!out.join("comparison.json").exists() && !out.join("profile.csv").exists());
    assert!(out.join("unconverged_last_iterate.csv").exists());
}
