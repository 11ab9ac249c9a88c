//! `granflow fit model` run as a user runs it, on synthetic DEM points generated from the
//! thesis's Table 6.3 model with fixed-seed noise, and the params.toml round trip through
//! `granflow state --params` and `granflow framework --params`.

use std::path::Path;
use std::process::{Command, Output};

use granflow_rheology::ModelKind;
use granflow_rheology::presets::preset;

fn granflow(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_granflow")).args(args).output().expect("run granflow")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn fails(args: &[&str]) -> String {
    let o = granflow(args);
    assert!(
        !o.status.success(),
        "expected failure of {args:?}; stdout {}",
        String::from_utf8_lossy(&o.stdout)
    );
    stderr(&o)
}

/// Fixed-seed normals (SplitMix64, Box–Muller).
fn normals(seed: u64, n: usize) -> Vec<f64> {
    let mut state = seed;
    let mut u = move || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        (((z ^ (z >> 31)) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| {
            let (a, b) = (u(), u());
            (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
        })
        .collect()
}

/// A points table of the Table 6.3 stress-coefficient model with 3 % noise on σz and τxz (and
/// that as their standard errors), in the columns of a campaign's points.csv.
fn write_points(path: &Path, voids: &[f64], velocities: &[f64]) -> usize {
    let model = preset("table-6.3").expect("preset").build(ModelKind::StressCoefficient).expect("model");
    let noise = normals(42, 2 * voids.len() * velocities.len());
    let mut text = String::from(
        "point,status,void_ratio,sigma_z,sigma_z_err,tau_xz,tau_xz_err,shear_velocity,diameter,density\n",
    );
    let mut rows = 0;
    for &e in voids {
        for &gd in velocities {
            let Ok(s) = model.state(e, gd, 1095.0) else { continue };
            let sz = s.sigma_z * (0.03 * noise[2 * rows]).exp();
            let tx = s.tau_xz * (0.03 * noise[2 * rows + 1]).exp();
            text.push_str(&format!(
                "p{rows},done,{e},{sz},{},{tx},{},{gd},0.04,1095\n",
                0.03 * sz,
                0.03 * tx
            ));
            rows += 1;
        }
    }
    std::fs::write(path, text).expect("write points");
    rows
}

fn json_file(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("read")).expect("json")
}

#[test]
fn fits_writes_every_file_and_its_params_toml_drives_state_and_framework() {
    let dir = tempfile::tempdir().expect("tempdir");
    let points = dir.path().join("points.csv");
    let n = write_points(&points, &[0.70, 0.74, 0.78, 0.81, 0.83, 0.87, 0.92, 1.0], &[0.1, 0.25, 0.6, 1.5]);
    assert!(n >= 20, "{n}");
    let out = dir.path().join("fit");
    let (p, o) = (points.to_str().expect("utf8"), out.to_str().expect("utf8"));
    let run =
        granflow(&["fit", "model", p, "--model", "stress-coefficient", "--random-starts", "1", "--out", o]);
    assert!(run.status.success(), "{}", stderr(&run));
    for f in
        ["fit.json", "residuals.csv", "params.toml", "fit-model.png", "fit-model.svg", "granflow-run.json"]
    {
        assert!(out.join(f).is_file(), "missing {f}");
    }
    let fit = json_file(&out.join("fit.json"));
    assert_eq!(fit["model"], "stress-coefficient");
    assert_eq!(fit["points"].as_u64(), Some(n as u64));
    let params = fit["parameters"].as_array().expect("parameters");
    let free: Vec<&serde_json::Value> = params.iter().filter(|p| p["free"] == true).collect();
    assert_eq!(free.len(), 6);
    for p in &free {
        let (v, se) = (p["value"].as_f64().expect("value"), p["standard_error"].as_f64().expect("se"));
        assert!(se > 0.0 && se < v.abs(), "{p}");
    }
    // Table 6.3's e* = 0.85 is recovered within three standard errors.
    let e_star = params.iter().find(|p| p["key"] == "random_loose_void_ratio").expect("e*");
    let (v, se) = (e_star["value"].as_f64().expect("v"), e_star["standard_error"].as_f64().expect("se"));
    assert!((v - 0.85).abs() < 3.0 * se, "e* = {v} ± {se}");
    assert_eq!(fit["correlation"].as_array().map(Vec::len), Some(6));
    assert_eq!(fit["reference_name"], "table-6.3");
    for key in ["fit", "reference"] {
        let rms = fit[key]["rms_relative_error_sigma_z"].as_f64().expect("rms");
        assert!(rms > 0.01 && rms < 0.05, "{key}: {rms}");
    }

    // residuals.csv: one row a point, and the fitted σz of a row is what `granflow state` gives
    // with the written params.toml — on the start preset and on another one that builds the model.
    let csv = std::fs::read_to_string(out.join("residuals.csv")).expect("csv");
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), n);
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no {name}"));
    let row = &rows[3];
    let (e, gd) = (row[col("void_ratio")], row[col("shear_velocity")]);
    let sz_model: f64 = row[col("sigma_z_model")].parse().expect("σz");
    let tau_model: f64 = row[col("tau_xz_model")].parse().expect("τ");
    let params_toml = out.join("params.toml");
    let pt = params_toml.to_str().expect("utf8");
    for preset_name in ["table-6.3", "table-6.5"] {
        let s = granflow(&[
            "state",
            "--model",
            "stress-coefficient",
            "--preset",
            preset_name,
            "--params",
            pt,
            "--void-ratio",
            e,
            "--shear-velocity",
            gd,
            "--json",
        ]);
        assert!(s.status.success(), "{}", stderr(&s));
        let v: serde_json::Value = serde_json::from_slice(&s.stdout).expect("json");
        let (sz, tau) = (v["sigma_z"].as_f64().expect("σz"), v["tau_xz"].as_f64().expect("τ"));
        assert!((sz - sz_model).abs() <= 1e-12 * sz_model, "{preset_name}: {sz} vs {sz_model}");
        assert!((tau - tau_model).abs() <= 1e-12 * tau_model, "{preset_name}: {tau} vs {tau_model}");
    }
    // Without the params file the preset gives something else (the file is not a no-op).
    let s = granflow(&[
        "state",
        "--model",
        "stress-coefficient",
        "--preset",
        "table-6.3",
        "--void-ratio",
        e,
        "--shear-velocity",
        gd,
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&s.stdout).expect("json");
    assert!((v["sigma_z"].as_f64().expect("σz") - sz_model).abs() > 1e-9 * sz_model);
    let fw = dir.path().join("fw");
    let f = granflow(&[
        "framework",
        "--model",
        "stress-coefficient",
        "--preset",
        "table-6.3",
        "--params",
        pt,
        "--void-ratio",
        "0.75,0.9",
        "--shear-velocity",
        "0.5",
        "--out",
        fw.to_str().expect("utf8"),
    ]);
    assert!(f.status.success(), "{}", stderr(&f));

    // A second run into the same folder needs --force.
    let again =
        fails(&["fit", "model", p, "--model", "stress-coefficient", "--random-starts", "0", "--out", o]);
    assert!(again.contains("--force"), "{again}");
    let forced = granflow(&[
        "fit",
        "model",
        p,
        "--model",
        "stress-coefficient",
        "--random-starts",
        "0",
        "--fix",
        "beta1.m3=0.5",
        "--out",
        o,
        "--force",
    ]);
    assert!(forced.status.success(), "{}", stderr(&forced));
    let fit = json_file(&out.join("fit.json"));
    let m3 =
        fit["parameters"].as_array().expect("p").iter().find(|p| p["key"] == "beta1.m3").expect("m3").clone();
    assert_eq!(m3["free"], false);
    assert_eq!(m3["value"].as_f64(), Some(0.5));
}

#[test]
fn savage_1982_fit_is_no_worse_than_its_table_6_1_reference() {
    // Savage (1982) fitted to points of the stress-coefficient model: the reference is then
    // Table 6.1 (the thesis's Savage 1982 set), and the fit, which starts from it, cannot end
    // with a larger weighted error on the same points.
    let dir = tempfile::tempdir().expect("tempdir");
    let points = dir.path().join("points.csv");
    write_points(&points, &[0.72, 0.78, 0.87, 0.95, 1.05], &[0.2, 0.8, 2.0]);
    let out = dir.path().join("s82");
    let run = granflow(&[
        "fit",
        "model",
        points.to_str().expect("utf8"),
        "--model",
        "savage1982",
        "--random-starts",
        "0",
        "--out",
        out.to_str().expect("utf8"),
    ]);
    assert!(run.status.success(), "{}", stderr(&run));
    let fit = json_file(&out.join("fit.json"));
    assert_eq!(fit["reference_name"], "table-6.1");
    let chi = |k: &str| fit[k]["chi_square"].as_f64().expect("chi");
    assert!(chi("fit") <= chi("reference"), "{} > {}", chi("fit"), chi("reference"));
}

#[test]
fn bad_requests_are_refused_with_the_reason() {
    let dir = tempfile::tempdir().expect("tempdir");
    let points = dir.path().join("points.csv");
    write_points(&points, &[0.75, 0.9], &[0.3, 1.0]);
    let p = points.to_str().expect("utf8");
    let out = dir.path().join("o");
    let o = out.to_str().expect("utf8");
    let sc = ["fit", "model", p, "--model", "stress-coefficient", "--out", o];
    let with =
        |extra: &[&'static str]| -> Vec<&str> { sc.iter().copied().chain(extra.iter().copied()).collect() };
    let e = fails(&with(&["--fix", "beta1.m9=1"]));
    assert!(e.contains("beta1.m9") && e.contains("beta1.m2"), "{e}");
    let e = fails(&with(&["--bound", "restitution=0.9:0.5"]));
    assert!(e.contains("restitution") && e.contains("below the upper"), "{e}");
    let e = fails(&with(&["--bound", "restitution"]));
    assert!(e.contains("KEY=LOWER:UPPER"), "{e}");
    let e = fails(&with(&["--fix", "restitution=abc"]));
    assert!(e.contains("not a number"), "{e}");
    let e = fails(&with(&["--preset", "table-9"]));
    assert!(e.contains("table-9") && e.contains("table-6.3"), "{e}");
    let e = fails(&with(&["--reference", "table-6.2"]));
    assert!(e.contains("table-6.2"), "{e}");
    // 4 points × 2 residuals for 6 free parameters is enough; with 2 fixed less so: free all 12
    // parameters and the 8 residuals are too few.
    let e = fails(&with(&[
        "--free",
        "beta1.m1",
        "--free",
        "beta1.m4",
        "--free",
        "critical_state.gamma",
        "--free",
        "critical_state.lambda",
        "--free",
        "critical_state.friction",
        "--free",
        "quasi_static_inertial_number",
    ]));
    assert!(e.contains("12 free parameters"), "{e}");
    assert!(!out.exists(), "a refused run must not create its folder");
    let e = fails(&["fit", "model", "/nonexistent/points.csv", "--model", "mu-i", "--out", o]);
    assert!(e.contains("/nonexistent/points.csv"), "{e}");
}

/// μ(I) calibrated on granflow's own DEM campaign (examples/fit/granflow-thesis-framework.csv,
/// a granflow result) with e and μ at the measured stress: it must describe the points better
/// than the Jop et al. (2006) set it starts from. The bounds are regression values of granflow
/// itself (docs/fit-model.md: fitted e 0.0089, μ 1.3 %; reference 0.024, 15 %), not thesis data.
#[test]
fn void_ratio_friction_fit_of_the_dem_campaign_beats_its_reference() {
    let d = tempfile::tempdir().expect("tempdir");
    let table =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/fit/granflow-thesis-framework.csv");
    let out = d.path().join("fit");
    let o = granflow(&[
        "fit",
        "model",
        table.to_str().expect("utf-8"),
        "--model",
        "mu-i",
        "--formulation",
        "void-ratio-friction",
        "--out",
        out.to_str().expect("utf-8"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("fit.json")).expect("fit.json"))
            .expect("json");
    let get = |set: &str, k: &str| v[set][k].as_f64().unwrap_or_else(|| panic!("{set}.{k}: {}", v[set]));
    let (fe, fm) = (get("fit", "rms_error_void_ratio"), get("fit", "rms_relative_error_friction_at_stress"));
    let (re, rm) =
        (get("reference", "rms_error_void_ratio"), get("reference", "rms_relative_error_friction_at_stress"));
    assert!(fe < 0.015 && fm < 0.03, "fit: e {fe}, μ {fm}");
    assert!(fe < re && fm < rm, "fit e {fe} μ {fm} against reference e {re} μ {rm}");
}
