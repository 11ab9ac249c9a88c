//! `granflow state` and `granflow framework` run as a user runs them: the built binary, its
//! stdout, stderr, exit status and files.

use std::path::Path;
use std::process::{Command, Output};

fn granflow(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_granflow")).args(args).output().expect("run granflow")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Runs and expects failure; returns stderr.
fn fails(args: &[&str]) -> String {
    let o = granflow(args);
    assert!(!o.status.success(), "expected failure of {args:?}; stdout {}", stdout(&o));
    stderr(&o)
}

const SC: [&str; 4] = ["--model", "stress-coefficient", "--preset", "table-6.3"];

/// The words of a command line (no argument here contains a space).
fn words(line: &str) -> Vec<&str> {
    line.split_whitespace().collect()
}

/// Parses the one JSON object a command printed.
fn json(o: &Output) -> serde_json::Value {
    assert!(o.status.success(), "{}", stderr(o));
    serde_json::from_str(stdout(o).trim()).expect("one JSON object")
}

#[test]
fn state_json_has_the_issue_keys_and_the_model_parts() {
    let mut args = vec!["state"];
    args.extend(SC);
    args.extend(["--void-ratio", "0.75", "--shear-velocity", "0.443", "--json"]);
    let o = granflow(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(stdout(&o).trim()).expect("one JSON object");
    for key in ["sigma_z", "tau_xz", "mu", "T", "I", "regime", "F1", "e_cs", "beta1", "beta2", "beta3"] {
        assert!(v.get(key).is_some(), "missing {key}: {v}");
    }
    let (s, t, mu) =
        (v["sigma_z"].as_f64().unwrap(), v["tau_xz"].as_f64().unwrap(), v["mu"].as_f64().unwrap());
    assert!((t / s - mu).abs() < 1e-15);
    // I = γ̇d √(ρ/σz) with the default ρ = 1095 kg/m³; γ̇ = γ̇d/d with the default d = 0.04 m.
    assert!((v["I"].as_f64().unwrap() - 0.443 * (1095.0 / s).sqrt()).abs() < 1e-15);
    assert!((v["shear_rate"].as_f64().unwrap() - 0.443 / 0.04).abs() < 1e-12);
    assert_eq!(v["regime"], "intermediate");
    let f1 = v["F1"].as_f64().unwrap();
    assert!(f1 > 0.0 && f1 < 1.0);
}

#[test]
fn state_json_of_models_without_coefficients_or_temperature() {
    let v = json(&granflow(&words(
        "state --model savage1982 --preset table-6.1 --void-ratio 0.9 --shear-velocity 1 --json",
    )));
    assert!(v.get("F1").is_none() && v.get("beta3").is_none() && v["T"].as_f64().unwrap() > 0.0);
    assert_eq!(v["regime"], "collisional");
    let v = json(&granflow(&words(
        "state --model mu-i --preset jop-2006 --void-ratio 0.8 --shear-velocity 1 --json",
    )));
    assert!(v["T"].is_null(), "{v}");
    assert!(v["notes"].to_string().contains("no granular temperature"));
}

#[test]
fn state_table_and_inverse() {
    let mut args = vec!["state"];
    args.extend(SC);
    args.extend(words("--void-ratio 0.75 --shear-velocity 0.443 --density 2650 --diameter 0.001"));
    let o = granflow(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = stdout(&o);
    let rate = out.lines().find(|l| l.starts_with("shear rate")).expect("rate line");
    assert!(rate.contains(" 443 ") && rate.contains("d = 0.001 m"), "{rate}");
    assert!(out.contains("sigma_z") && out.contains("F1") && out.contains("regime"), "{out}");
    // Stress-controlled: σz and γ̇d give back e.
    let s82 = "state --model savage1982 --preset table-6.1";
    let sigma =
        json(&granflow(&words(&format!("{s82} --void-ratio 0.8 --shear-velocity 1 --json"))))["sigma_z"]
            .as_f64()
            .unwrap();
    let v = json(&granflow(&words(&format!("{s82} --sigma-z {sigma} --shear-velocity 1 --json"))));
    let e = v["e"].as_f64().unwrap();
    assert!((e - 0.8).abs() < 1e-10, "{e}");
    // A target inside the jump at e* says so.
    let mut args = vec!["state"];
    args.extend(SC);
    args.extend(words("--sigma-z 7.9 --shear-velocity 0.0247"));
    let err = fails(&args);
    assert!(err.contains("jumps"), "{err}");
}

#[test]
fn bad_state_input_is_a_clear_error() {
    let s82 = "state --model savage1982 --preset table-6.1";
    for (line, needle) in [
        (format!("{s82} --void-ratio 0.5 --shear-velocity 1"), "void_ratio"),
        (format!("{s82} --void-ratio 0.8 --shear-velocity -1"), "shear_velocity"),
        (format!("{s82} --void-ratio 0.8 --shear-velocity 1 --density -3"), "--density"),
        (format!("{s82} --void-ratio 0.8 --shear-velocity 1 --diameter 0"), "--diameter"),
        (format!("{s82} --void-ratio 0.8"), "exactly two"),
        (
            "state --model savage9 --preset table-6.1 --void-ratio 0.8 --shear-velocity 1".into(),
            "valid models",
        ),
        (
            "state --model savage1982 --preset table-7 --void-ratio 0.8 --shear-velocity 1".into(),
            "valid presets",
        ),
        (
            "state --model louge2003 --preset table-6.2 --void-ratio 0.8 --shear-velocity 1".into(),
            "restitution",
        ),
    ] {
        let err = fails(&words(&line));
        assert!(err.contains(needle), "{line}: {err}");
    }
}

#[test]
fn params_file_overrides_the_preset_and_rejects_unknown_keys() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = dir.path().join("p.toml");
    let path = p.to_str().expect("utf-8 path");
    let run = |extra: &str| {
        granflow(&words(&format!(
            "state --model savage1982 --preset table-6.1 --void-ratio 0.8 --shear-velocity 1 --json {extra}"
        )))
    };
    let base = json(&run(""));
    std::fs::write(&p, "restitution = 0.75\n[critical_state]\nfriction = 0.5\n").expect("write");
    let v = json(&run(&format!("--params {path}")));
    assert_ne!(v["sigma_z"], base["sigma_z"]);
    assert!(v["source"].as_str().unwrap().contains("overrides"));
    std::fs::write(&p, "restitutoin = 0.75\n").expect("write");
    let err = stderr(&run(&format!("--params {path}")));
    assert!(err.contains("restitutoin") && err.contains("p.toml"), "{err}");
    std::fs::write(&p, "restitution = 1.5\n").expect("write");
    let err = stderr(&run(&format!("--params {path}")));
    assert!(err.contains("restitution") && err.contains("(0, 1]"), "{err}");
}

fn read(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

#[test]
fn framework_writes_the_csv_json_and_the_four_plane_figures() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("fw");
    let o = granflow(&words(&format!(
        "framework --model stress-coefficient,savage1982,mu-i --preset table-6.3 --void-ratio 0.60:1.30:0.01 \
         --shear-velocity 0.0247,0.247,1 --set mu_i.static_friction=0.3819 --out {}",
        out.to_str().expect("path")
    )));
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = read(&out, "framework.csv");
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("model,e,gd,sigma_z,tau_xz,mu,T,I,F1,e_cs,beta1,beta2,beta3,regime,note"));
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 3 * 71 * 3);
    // e = 0.60 < e_m = 0.6393 of v_s^m = 0.61: an invalid state with empty cells and a note.
    let invalid = rows.iter().find(|r| r.starts_with("stress-coefficient,0.6,0.0247,")).expect("row");
    assert!(invalid.contains(",,,,,,,,,,,,") && invalid.contains("void_ratio"), "{invalid}");
    // Savage 1982 rows have no stress coefficients; μ(I) rows have no temperature; each says so.
    let s82 = rows.iter().find(|r| r.starts_with("savage1982,0.8,0.247,")).expect("row");
    let cells: Vec<&str> = s82.split(',').collect();
    assert!(
        !cells[3].is_empty() && cells[8].is_empty() && s82.contains("stress-coefficient model only"),
        "{s82}"
    );
    let mui = rows.iter().find(|r| r.starts_with("mu-i,0.8,0.247,")).expect("row");
    assert!(mui.split(',').nth(6) == Some("") && mui.contains("no granular temperature"), "{mui}");
    // A stress-coefficient row at e = e* is pure kinetic theory: F1 = 1, β2 = 0.
    let star = rows.iter().find(|r| r.starts_with("stress-coefficient,0.85,1,")).expect("row");
    let cells: Vec<&str> = star.split(',').collect();
    assert_eq!((cells[8], cells[11], cells[13]), ("1", "0", "collisional"), "{star}");
    let json: serde_json::Value = serde_json::from_str(&read(&out, "framework.json")).expect("json");
    assert_eq!(json["rows"], 639);
    assert_eq!(json["density"], 1095.0);
    for m in ["stress-coefficient", "savage1982", "mu-i"] {
        for ext in ["png", "svg"] {
            let f = out.join(format!("framework-{m}.{ext}"));
            let bytes = std::fs::read(&f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
            assert!(bytes.len() > 10_000, "{} is {} bytes", f.display(), bytes.len());
        }
    }
    assert!(stdout(&o).contains("639 rows"));
}

#[test]
fn bad_framework_input_is_a_clear_error() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("x");
    let out = out.to_str().expect("path");
    let line = |vr: &str, gd: &str| {
        format!(
            "framework --model savage1982 --preset table-6.1 --void-ratio {vr} --shear-velocity {gd} --out {out}"
        )
    };
    for (vr, gd, needle) in [
        ("0.6:1.3:0", "1", "STEP"),
        ("1.3:0.6:0.01", "1", "below START"),
        ("0.6:x:0.01", "1", "not a number"),
        ("0.6:1.3:0.01", "1,-2", "--shear-velocity"),
    ] {
        let line = line(vr, gd);
        let args = words(&line);
        let err = fails(&args);
        assert!(err.contains(needle), "{vr} {gd}: {err}");
    }
    assert!(!Path::new(out).exists(), "no output folder for rejected input");
}
