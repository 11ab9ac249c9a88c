//! `granflow fit framework` run as a user runs it: on the shipped thesis table, on points of a
//! model preset with noise, and on bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use granflow_rheology::ModelKind;
use granflow_rheology::presets::preset;

fn granflow(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_granflow")).args(args).output().expect("run granflow")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn example(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/fit").join(name)
}

fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("read JSON")).expect("JSON")
}

/// Every number in `v` is finite; returns how many there are.
fn finite_numbers(v: &serde_json::Value, at: &str) -> usize {
    match v {
        serde_json::Value::Number(n) => {
            let x = n.as_f64().expect("number");
            assert!(x.is_finite(), "{at} = {x}");
            1
        }
        serde_json::Value::Array(a) => {
            a.iter().enumerate().map(|(i, x)| finite_numbers(x, &format!("{at}[{i}]"))).sum()
        }
        serde_json::Value::Object(o) => o.iter().map(|(k, x)| finite_numbers(x, &format!("{at}.{k}"))).sum(),
        _ => 0,
    }
}

const PLANES: [&str; 4] = ["plane-e-sigma", "plane-tau-sigma", "plane-mu-i", "plane-e-t"];

fn assert_outputs(out: &Path) {
    for f in ["framework.json", "points.csv"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    for p in PLANES {
        for ext in ["png", "svg"] {
            let f = out.join(format!("{p}.{ext}"));
            assert!(std::fs::metadata(&f).map(|m| m.len() > 1000).unwrap_or(false), "{}", f.display());
        }
    }
}

#[test]
fn shipped_thesis_table_is_classified_and_says_what_it_cannot_fit() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("fw");
    let table = example("thesis-ring-shear.csv");
    let args = ["fit", "framework", table.to_str().expect("utf-8"), "--out", out.to_str().expect("utf-8")];
    let o = granflow(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_outputs(&out);
    let v = read_json(&out.join("framework.json"));
    assert!(finite_numbers(&v, "framework.json") > 20);
    let rows = std::fs::read_to_string(&table).expect("table").lines().count() - 1;
    let c = &v["counts"];
    assert_eq!(c["points"].as_u64(), Some(rows as u64));
    let by_regime = ["quasi_static", "intermediate", "collisional"].map(|k| c[k].as_u64().expect(k));
    assert_eq!(by_regime.iter().sum::<u64>(), rows as u64);
    // The thesis's tabulated DEM states are all rapid (I ≈ 0.26–0.51 ≫ 10⁻³) and each group is at
    // one prescribed σz: no CSL, no supercritical line, and the reasons are written down.
    assert_eq!(by_regime[0], 0);
    assert!(v["csl"].is_null());
    let reasons: Vec<String> = v["not_fitted"]
        .as_array()
        .expect("not_fitted")
        .iter()
        .map(|r| format!("{}: {}", r["part"].as_str().unwrap_or(""), r["reason"].as_str().unwrap_or("")))
        .collect();
    assert!(
        reasons.iter().any(|r| r.starts_with("critical state line") && r.contains("quasi-static")),
        "{reasons:?}"
    );
    assert!(reasons.iter().any(|r| r.contains("σz spans only")), "{reasons:?}");
    assert!(stderr(&o).contains("not fitted: critical state line"), "{}", stderr(&o));
    // points.csv: one row per point, with a regime and the inertial number of the row's values.
    let csv = std::fs::read_to_string(out.join("points.csv")).expect("points.csv");
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).expect(name);
    let mut n = 0;
    for line in lines {
        let cells: Vec<&str> = line.split(',').collect();
        let num = |name: &str| cells[col(name)].parse::<f64>().expect(name);
        assert!(["quasi-static", "intermediate", "collisional"].contains(&cells[col("regime")]), "{line}");
        let i = num("shear_velocity") * (num("density") / num("sigma_z")).sqrt();
        assert!((num("I") - i).abs() < 1e-12 * i, "{line}");
        n += 1;
    }
    assert_eq!(n, rows);
    // --strict turns the missing parts into a failure; the folder is refused without --force.
    let strict = granflow(&[&args[..], &["--force", "--strict"]].concat());
    assert!(!strict.status.success() && stderr(&strict).contains("--strict"), "{}", stderr(&strict));
    let again = granflow(&args);
    assert!(!again.status.success() && stderr(&again).contains("--force"), "{}", stderr(&again));
}

/// SplitMix64 → standard normal (Box–Muller), a fixed-seed noise source.
struct Rng(u64);

impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

#[test]
fn points_of_the_savage_1982_preset_give_back_its_critical_state_line() {
    let set = preset("table-6.1").expect("preset");
    let model = set.build(ModelKind::Savage1982).expect("model");
    let mut rng = Rng(11);
    let mut text = String::from(
        "point,void_ratio,void_ratio_err,sigma_z,sigma_z_err,tau_xz,tau_xz_err,shear_velocity,diameter,density\n",
    );
    let mut row = |name: String, e: f64, gd: f64| {
        let st = model.state(e, gd, 1095.0).expect("state");
        let (se, ss, st_) = (0.002, 0.01 * st.sigma_z, 0.01 * st.tau_xz);
        text.push_str(&format!(
            "{name},{},{se},{},{ss},{},{st_},{gd},0.04,1095\n",
            e + se * rng.normal(),
            st.sigma_z + ss * rng.normal(),
            st.tau_xz + st_ * rng.normal()
        ));
    };
    for k in 0..8 {
        row(format!("qs{k}"), 0.70 + 0.0125 * k as f64, 1e-4);
    }
    for (g, gd) in [0.5, 1.0, 2.0, 4.0].into_iter().enumerate() {
        for k in 0..20 {
            row(format!("g{g}-{k}"), 0.70 + 0.025 * k as f64, gd);
        }
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let table = dir.path().join("points.csv");
    std::fs::write(&table, text).expect("write table");
    let out = dir.path().join("fw");
    let o = granflow(&[
        "fit",
        "framework",
        table.to_str().expect("utf-8"),
        "--out",
        out.to_str().expect("utf-8"),
        "--preset",
        "table-6.1",
        "--strict",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_outputs(&out);
    let v = read_json(&out.join("framework.json"));
    finite_numbers(&v, "framework.json");
    assert_eq!(v["model"]["model"], "savage1982");
    let csl = &v["csl"];
    for (key, truth) in [
        ("gamma", set.critical_state.gamma),
        ("lambda", set.critical_state.lambda),
        ("mu_cs", set.critical_state.friction),
    ] {
        let (x, err) = (csl[key].as_f64().expect(key), csl[format!("{key}_err")].as_f64().expect("err"));
        assert!(err > 0.0 && (x - truth).abs() <= 3.0 * err, "{key} = {x} ± {err}, preset {truth}");
    }
    for key in ["omega", "omega_err", "kappa", "kappa_err"] {
        assert!(v["cibl"][key].as_f64().is_some_and(f64::is_finite), "cibl.{key}: {}", v["cibl"]);
    }
    assert_eq!(v["counts"]["boundary_points"].as_u64(), Some(4));
    assert_eq!(v["not_fitted"].as_array().map(Vec::len), Some(0));
}

#[test]
fn bad_tables_and_flags_are_named() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("fw");
    let o = granflow(&["fit", "framework", "/nonexistent/points.csv", "--out", out.to_str().expect("utf-8")]);
    assert!(!o.status.success() && stderr(&o).contains("/nonexistent/points.csv"), "{}", stderr(&o));
    let table = dir.path().join("t.csv");
    std::fs::write(&table, "void_ratio,sigma_z,tau_xz,shear_velocity,diameter\n0.8,1000,300,0.1,0.04\n")
        .expect("write");
    let o = granflow(&[
        "fit",
        "framework",
        table.to_str().expect("utf-8"),
        "--out",
        out.to_str().expect("utf-8"),
    ]);
    assert!(!o.status.success() && stderr(&o).contains("density"), "{}", stderr(&o));
    let shipped = example("thesis-ring-shear.csv");
    let o = granflow(&[
        "fit",
        "framework",
        shipped.to_str().expect("utf-8"),
        "--out",
        out.to_str().expect("utf-8"),
        "--kinetic-tolerance",
        "-1",
    ]);
    assert!(!o.status.success() && stderr(&o).contains("kinetic_tolerance"), "{}", stderr(&o));
    assert!(!out.exists(), "no output folder for a refused run");
}
