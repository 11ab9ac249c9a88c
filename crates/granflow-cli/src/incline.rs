//! `granflow incline`: steady fully developed inclined flow (thesis Sec. 6.4) from a TOML config.
//!
//! Writes, into `--out DIR`:
//! - `profile.csv`: one row per node, header
//!   `Z,v_s,u_hat,T_hat,F1,beta1,beta2,beta3,regime` followed by SI columns (see [`PROFILE_HEADER`]);
//! - `summary.json`: convergence (`converged`, `iterations`, `residual_max` = R1,
//!   `residual_scaled` = R2), `slip_velocity_hat`, `surface_velocity_hat`, `wall_seconds` and more;
//! - `profiles.png` and `profiles.svg`: v_s, û, T̂ and F1 against Z (like thesis Figs. 6.8–6.10),
//!   with the points of `--compare FILE.csv` overlaid;
//! - `comparison.json` (with `--compare`): model-minus-measured differences of v_s, û and T̂ at the
//!   measured Z (model interpolated linearly), slip and surface velocity, computed by
//!   [`granflow_incline::compare()`]; keys in docs/incline.md, "Comparing with measured or DEM
//!   profiles".
//!
//! An unconverged solve is never written as `profile.csv`: the command writes `summary.json`
//! (with `"converged": false`) and the last iterate as `unconverged_last_iterate.csv`, removes a
//! stale `profile.csv`/`profiles.*`/`comparison.json` from an earlier run, and exits non-zero with
//! the diagnostic.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, bail};
use granflow_incline::{
    GuessProfile, InclineConfig, InclineSummary, MeasuredProfile, Profile, ProfileComparison, SolveResult,
    solve,
};
use granflow_plot::{Figure, Marker, Panel, Series};

use crate::output::{CsvTable, Reuse, cell, prepare_out_dir, write_json};
use crate::settings::{SetArgs, read_config};

/// Flags of `granflow incline`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The case: a TOML file with `[rheology]`, `[geometry]`, `[boundary]` and optional `[solver]`
    /// tables (see docs/incline.md and examples/incline/).
    pub config: PathBuf,
    /// Output folder (created if needed).
    #[arg(long)]
    pub out: PathBuf,
    /// Measured profile points to overlay on profiles.png and compare in comparison.json: a CSV
    /// with a column `Z` and any of `v_s`, `u_hat`, `T_hat`, `F1` and the errors `v_s_err`,
    /// `u_hat_err`, `T_hat_err` (dimensionless as in profile.csv; empty cells are skipped).
    #[arg(long)]
    pub compare: Option<PathBuf>,
    /// A parameter file (the `--params` format of `granflow state`, e.g. the params.toml of
    /// `granflow fit model`): its keys replace those of the config's `[rheology.params]`
    /// (applied before `--set`).
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// `--set KEY=VALUE` overrides of config keys (e.g. `--set geometry.angle_deg=24`,
    /// `--set rheology.params.beta1.m2=300`).
    #[command(flatten)]
    pub set: SetArgs,
    /// Replace the earlier run of this command in the output folder (its files only).
    #[arg(long)]
    pub force: bool,
}

/// Header of profile.csv: Z, v_s, û, T̂ (dimensionless, Eq. 6.22j), F1, β1–β3 and the regime, then
/// SI columns (docs/incline.md, "Outputs").
pub const PROFILE_HEADER: [&str; 20] = [
    "Z",
    "v_s",
    "u_hat",
    "T_hat",
    "F1",
    "beta1",
    "beta2",
    "beta3",
    "regime",
    "z_m",
    "u_m_per_s",
    "T_m2_per_s2",
    "shear_rate_per_s",
    "sigma_z_Pa",
    "tau_xz_Pa",
    "frictional_normal_stress_Pa",
    "collisional_normal_stress_Pa",
    "overburden_Pa",
    "energy_flux_W_per_m2",
    "inertial_number",
];

/// Reads the initial-guess CSV (header with at least Z, v_s, u_hat and, for kinetic models, T_hat).
fn read_guess(path: &Path) -> anyhow::Result<GuessProfile> {
    let cols = read_columns(path, &["Z", "v_s", "u_hat", "T_hat"])?;
    let need = |name: &str, k: usize| -> anyhow::Result<Vec<f64>> {
        cols[k]
            .iter()
            .map(|x| x.with_context(|| format!("{}: column `{name}` has an empty cell", path.display())))
            .collect()
    };
    Ok(GuessProfile {
        z: need("Z", 0)?,
        solid_fraction: need("v_s", 1)?,
        velocity: need("u_hat", 2)?,
        temperature: if cols[3].iter().all(Option::is_some) { need("T_hat", 3)? } else { Vec::new() },
    })
}

/// Reads the named numeric columns of a CSV (missing column: all `None`; empty cell: `None`).
/// Column `Z` is required.
/// Most rows of a `--compare` or initial-guess CSV.
const MAX_CSV_ROWS: usize = 1_000_000;
/// Largest magnitude of a value in those files (dimensionless profiles).
const MAX_CSV_VALUE: f64 = 1e6;

fn read_columns(path: &Path, names: &[&str]) -> anyhow::Result<Vec<Vec<Option<f64>>>> {
    let mut rdr = csv::Reader::from_path(path).with_context(|| format!("reading {}", path.display()))?;
    let header = rdr.headers().with_context(|| format!("{}: no header", path.display()))?.clone();
    let idx: Vec<Option<usize>> = names.iter().map(|n| header.iter().position(|h| h.trim() == *n)).collect();
    if idx[0].is_none() {
        bail!(
            "{}: needs a column `{}` (header: {})",
            path.display(),
            names[0],
            header.iter().collect::<Vec<_>>().join(",")
        );
    }
    let mut cols = vec![Vec::new(); names.len()];
    for (line, rec) in rdr.records().enumerate() {
        if line >= MAX_CSV_ROWS {
            bail!("{}: more than {MAX_CSV_ROWS} rows", path.display());
        }
        let rec = rec.with_context(|| format!("{}: row {}", path.display(), line + 2))?;
        for (k, i) in idx.iter().enumerate() {
            let v = match i.and_then(|i| rec.get(i)).map(str::trim) {
                None | Some("") => None,
                Some(s) => {
                    let v = s.parse::<f64>().with_context(|| {
                        format!(
                            "{}: row {}, column `{}`: `{s}` is not a number",
                            path.display(),
                            line + 2,
                            names[k]
                        )
                    })?;
                    // Dimensionless profile values are O(1–100); 1e308 once hung the plot.
                    if !(v.is_finite() && v.abs() <= MAX_CSV_VALUE) {
                        bail!(
                            "{}: row {}, column `{}`: {v} is outside [-{MAX_CSV_VALUE:e}, {MAX_CSV_VALUE:e}]",
                            path.display(),
                            line + 2,
                            names[k]
                        );
                    }
                    Some(v)
                }
            };
            cols[k].push(v);
        }
    }
    Ok(cols)
}

/// Columns read from a `--compare` CSV, in this order ([`plot`] uses 0–4, [`measured`] all).
const COMPARE_COLUMNS: [&str; 8] = ["Z", "v_s", "u_hat", "T_hat", "F1", "v_s_err", "u_hat_err", "T_hat_err"];

/// The measured columns of [`COMPARE_COLUMNS`] as the comparison takes them.
fn measured(cols: &[Vec<Option<f64>>]) -> MeasuredProfile<'_> {
    let col = |k: usize| cols.get(k).map_or(&[][..], Vec::as_slice);
    MeasuredProfile {
        z: col(0),
        solid_fraction: col(1),
        velocity_hat: col(2),
        temperature_hat: col(3),
        solid_fraction_err: col(5),
        velocity_hat_err: col(6),
        temperature_hat_err: col(7),
    }
}

/// comparison.json: the measured file's path and the comparison's keys.
#[derive(serde::Serialize)]
struct ComparisonFile<'a> {
    /// The `--compare` path as given.
    measured: String,
    #[serde(flatten)]
    comparison: &'a ProfileComparison,
}

/// The line printed after a comparison: the RMS differences of the compared quantities.
fn comparison_line(c: &ProfileComparison, path: &Path) -> String {
    let mut parts = Vec::new();
    for (name, q) in [("v_s", &c.solid_fraction), ("u_hat", &c.velocity_hat), ("T_hat", &c.temperature_hat)] {
        if let Some(q) = q {
            match q.rms_difference {
                Some(r) => parts.push(format!("{name} {r:.4e} ({} points)", q.points)),
                None => parts.push(format!("{name} — (no point within Z ∈ [0, 1])")),
            }
        }
    }
    if parts.is_empty() {
        parts.push("no v_s, u_hat or T_hat values to compare".to_string());
    }
    format!("RMS(model − measured) against {}: {}", path.display(), parts.join(", "))
}

fn write_profile(path: &Path, profile: &Profile) -> anyhow::Result<()> {
    let mut t = CsvTable::new(PROFILE_HEADER)?;
    for p in &profile.points {
        let c = p.coefficients;
        let f1 = c.map(|c| c.collisional_fraction).filter(|x| x.is_finite());
        t.row([
            cell(Some(p.height_hat)),
            cell(Some(p.solid_fraction)),
            cell(Some(p.velocity_hat)),
            cell(p.temperature_hat),
            cell(f1),
            cell(c.map(|c| c.beta1)),
            cell(c.map(|c| c.beta2)),
            cell(c.map(|c| c.beta3)),
            p.regime.as_str().to_string(),
            cell(Some(p.height)),
            cell(Some(p.velocity)),
            cell(p.temperature),
            cell(Some(p.shear_rate)),
            cell(Some(p.sigma_z)),
            cell(Some(p.tau_xz)),
            cell(p.frictional_normal_stress),
            cell(p.collisional_normal_stress),
            cell(Some(p.overburden)),
            cell(p.energy_flux),
            cell(Some(p.inertial_number)),
        ])?;
    }
    t.save(path)
}

/// The last iterate of an unconverged solve, raw (no derived columns, which may not exist).
fn write_last_iterate(path: &Path, result: &SolveResult) -> anyhow::Result<()> {
    let n = result.problem.geometry.nodes;
    let has_t = result.state.len() == 3 * n;
    let mut t = CsvTable::new(["Z", "v_s", "u_hat", "T_hat"])?;
    for i in 0..n {
        t.row([
            cell(Some(result.problem.node_height(i))),
            cell(Some(result.state[i])),
            cell(Some(result.state[n + i])),
            cell(has_t.then(|| result.state[2 * n + i])),
        ])?;
    }
    t.save(path)
}

fn plot(
    png: &Path,
    svg: &Path,
    profile: &Profile,
    title: &str,
    compare: Option<&[Vec<Option<f64>>]>,
) -> anyhow::Result<()> {
    let pts = &profile.points;
    let col = |f: &dyn Fn(&granflow_incline::ProfilePoint) -> Option<f64>| -> Vec<(f64, f64)> {
        pts.iter().filter_map(|p| f(p).filter(|x| x.is_finite()).map(|x| (x, p.height_hat))).collect()
    };
    let quantities = [
        ("solid fraction", "v_s", col(&|p| Some(p.solid_fraction))),
        ("velocity", "û = u/(gH sin θ)^½", col(&|p| Some(p.velocity_hat))),
        ("granular temperature", "T̂ = T/(g d cos θ)", col(&|p| p.temperature_hat)),
        ("collisional fraction", "F1", col(&|p| p.coefficients.map(|c| c.collisional_fraction))),
    ];
    let mut panels = Vec::new();
    for (k, (name, label, series)) in quantities.into_iter().enumerate() {
        if series.is_empty() {
            continue;
        }
        let mut panel = Panel::new(format!("{title}: {name}"), label, "Z = z/H");
        panel.y_range = Some((0.0, 1.0));
        panel.push(Series::line("model", series).with_marker(Marker::LinePoints).with_color(0));
        if let Some(cols) = compare {
            let measured: Vec<(f64, f64)> =
                cols[0].iter().zip(&cols[k + 1]).filter_map(|(z, x)| Some((((*x)?), (*z)?))).collect();
            if !measured.is_empty() {
                panel.push(Series::points("measured", measured).with_color(1));
            }
        }
        panels.push(panel);
    }
    let columns = panels.len().min(4);
    let mut fig = Figure::new(panels, columns);
    fig.panel_size = (420, 560);
    fig.save(png, svg).map_err(|e| anyhow::anyhow!("{e}"))
}

/// Runs `granflow incline`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let config: InclineConfig = match &args.params {
        None => read_config(&args.config, &args.set.set)?,
        Some(params) => {
            let shown = args.config.display().to_string();
            let text = std::fs::read_to_string(&args.config).with_context(|| format!("reading {shown}"))?;
            let mut table = granflow_config::parse_toml(&text, &shown)?;
            let ptext = std::fs::read_to_string(params)
                .with_context(|| format!("--params: reading {}", params.display()))?;
            let patch = granflow_config::parse_toml(&ptext, &params.display().to_string())?;
            let mut over = toml::Table::new();
            granflow_config::set_path(
                &mut over,
                &["rheology".to_string(), "params".to_string()],
                toml::Value::Table(patch),
            )?;
            granflow_campaign::merge_tables(&mut table, &over);
            granflow_config::apply_sets(&mut table, &args.set.set)?;
            granflow_config::from_table(table, &format!("{shown} with --params {}", params.display()))?
        }
    };
    let (problem, options) = config.problem().with_context(|| format!("{}", args.config.display()))?;
    let compare = match &args.compare {
        Some(p) => Some(read_columns(p, &COMPARE_COLUMNS)?),
        None => None,
    };
    let guess = match &config.solver.initial_guess {
        Some(p) => {
            let path = args.config.parent().map_or_else(|| p.clone(), |dir| dir.join(p));
            Some(read_guess(&path).with_context(|| format!("solver.initial_guess = {}", p.display()))?)
        }
        None => None,
    };
    prepare_out_dir(
        &args.out,
        "incline",
        &[
            "profile.csv",
            "profiles.png",
            "profiles.svg",
            "summary.json",
            "unconverged_last_iterate.csv",
            "comparison.json",
        ],
        Reuse::from_flags(false, args.force)?,
    )?;
    let start = Instant::now();
    let result = solve(&problem, &options, guess.as_ref())?;
    let wall_seconds = start.elapsed().as_secs_f64();
    let report = &result.report;
    let profile = if report.converged() { Some(result.profile()?) } else { None };
    let summary = InclineSummary::new(
        &config,
        &result,
        profile.as_ref(),
        options.tolerance,
        wall_seconds,
        args.config.display().to_string(),
    );
    let g = &problem.geometry;
    let out = &args.out;
    write_json(&out.join("summary.json"), &summary)?;
    let Some(profile) = profile else {
        for stale in ["profile.csv", "profiles.png", "profiles.svg", "comparison.json"] {
            remove_stale(&out.join(stale))?;
        }
        let last = out.join("unconverged_last_iterate.csv");
        write_last_iterate(&last, &result)?;
        bail!(
            "no converged solution: outcome `{}` after {} iterations, R1 = max|E| = {:.3e} (tolerance {:.1e}): {}. \
             The last iterate is in {} (not a result).",
            report.outcome.as_str(),
            report.iterations,
            report.residual_max,
            options.tolerance,
            report.message.as_deref().unwrap_or("no message"),
            last.display()
        );
    };
    write_profile(&out.join("profile.csv"), &profile)?;
    let title = format!("{} θ = {:.1}°", config.rheology.preset, g.inclination.to_degrees());
    plot(&out.join("profiles.png"), &out.join("profiles.svg"), &profile, &title, compare.as_deref())?;
    remove_stale(&out.join("unconverged_last_iterate.csv"))?;
    let comparison = match (&args.compare, &compare) {
        (Some(path), Some(cols)) => {
            let comparison = granflow_incline::compare(&profile, &measured(cols));
            let file = ComparisonFile { measured: path.display().to_string(), comparison: &comparison };
            write_json(&out.join("comparison.json"), &file)?;
            Some(comparison_line(&comparison, path))
        }
        _ => {
            remove_stale(&out.join("comparison.json"))?;
            None
        }
    };
    println!(
        "converged in {} iterations (R1 = {:.2e}, R2 = {:.2e}, {:.1} ms): slip û = {:.4}, surface û = {:.4}; wrote {}",
        report.iterations,
        report.residual_max,
        report.residual_scaled,
        wall_seconds * 1e3,
        profile.slip_velocity_hat(),
        profile.surface_velocity_hat(),
        out.display()
    );
    if let Some(line) = comparison {
        println!("{line}");
    }
    Ok(())
}

/// Removes a file left by an earlier run, if there is one.
fn remove_stale(path: &Path) -> anyhow::Result<()> {
    if path.exists() {
        std::fs::remove_file(path).with_context(|| format!("removing stale {}", path.display()))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn example(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/incline").join(name)
    }

    fn config_error(text: &str) -> String {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("c.toml");
        std::fs::write(&p, text).expect("write");
        match read_config::<InclineConfig>(&p, &[]).and_then(|c| c.problem().map_err(anyhow::Error::from)) {
            Ok(_) => panic!("accepted:\n{text}"),
            Err(e) => format!("{e:#}"),
        }
    }

    const GOOD: &str = r#"
[rheology]
model = "stress-coefficient"
preset = "table-6.5"
[geometry]
angle_deg = 23.0
depth_ratio = 18.0
nodes = 19
diameter = 0.004
density = 1095.0
[boundary]
specularity = 0.2443
wall_restitution = 0.65
wall_friction_angle_deg = 22.5
"#;

    #[test]
    fn shipped_configs_parse_into_the_tables_parameters() {
        for (file, theta, n, h, d, eps) in [
            ("table-6.4.toml", 26.0, 40, 39.0, 0.001, 0.6),
            ("table-6.5.toml", 23.0, 19, 18.0, 0.004, 0.65),
            ("table-6.6.toml", 23.0, 27, 26.0, 0.04, 0.7),
        ] {
            let c: InclineConfig = read_config(&example(file), &[]).expect(file);
            let (p, o) = c.problem().expect(file);
            assert_eq!(p.geometry.nodes, n);
            assert_eq!(p.geometry.depth_ratio, h);
            assert_eq!(p.geometry.diameter, d);
            assert!((p.geometry.inclination.to_degrees() - theta).abs() < 1e-12);
            assert_eq!(p.boundary.wall_restitution, eps);
            assert_eq!(o.tolerance, 1e-10);
            match p.model {
                granflow_incline::FlowModel::StressCoefficient(m) => assert_eq!(m.kinetic.restitution, eps),
                other => panic!("{other:?}"),
            }
            // The library's definition of the same case agrees.
            let name = file.trim_end_matches(".toml");
            assert_eq!(granflow_incline::thesis_case(name), Some(p), "{name}");
        }
    }

    #[test]
    fn bad_configs_name_the_key() {
        let unknown = GOOD.replace("nodes = 19", "nodes = 19\nnode = 3");
        assert!(config_error(&unknown).contains("node"));
        let bad_preset = GOOD.replace("table-6.5", "table-9.9");
        let msg = config_error(&bad_preset);
        assert!(msg.contains("rheology.preset") && msg.contains("table-6.4"), "{msg}");
        let bad_angle = GOOD.replace("angle_deg = 23.0", "angle_deg = 95.0");
        let msg = config_error(&bad_angle);
        assert!(msg.contains("geometry.angle_deg") && msg.contains("(0, 90)"), "{msg}");
        let bad_nodes = GOOD.replace("nodes = 19", "nodes = 3");
        assert!(config_error(&bad_nodes).contains("geometry.nodes"));
        let no_boundary = GOOD.split("[boundary]").next().unwrap().to_string();
        assert!(config_error(&no_boundary).contains("[boundary] is required"));
        let savage98 = GOOD.replace("stress-coefficient", "savage1998").replace("table-6.5", "table-6.2");
        assert!(config_error(&savage98).contains("savage1998"));
        let bad_model = GOOD.replace("stress-coefficient", "stress-coefficients");
        assert!(config_error(&bad_model).contains("stress-coefficients"));
        let bad_override = GOOD.replace(
            "preset = \"table-6.5\"",
            "preset = \"table-6.5\"\n[rheology.params]\nrestitution = 1.5",
        );
        let msg = config_error(&bad_override);
        assert!(msg.contains("restitution"), "{msg}");
        let bad_phi = GOOD.replace(
            "preset = \"table-6.5\"",
            "preset = \"table-6.5\"\n[rheology.params.critical_state]\nfriction_angle_deg = 91",
        );
        assert!(config_error(&bad_phi).contains("critical_state.friction_angle_deg"));
        let old_syntax = GOOD.replace(
            "preset = \"table-6.5\"",
            "preset = \"table-6.5\"\n[rheology.overrides]\nrestitution = 0.7",
        );
        let msg = config_error(&old_syntax);
        assert!(msg.contains("rheology.overrides was replaced by [rheology.params]"), "{msg}");
        let incomplete = GOOD
            .replace("table-6.5", "jop-2006")
            .replace("preset = \"jop-2006\"", "preset = \"jop-2006\"\n[rheology.params.beta1]\nm1 = 0.1");
        let msg = config_error(&incomplete);
        assert!(msg.contains("rheology.params.beta1.m2"), "{msg}");
        let typo_solver = format!("{GOOD}\n[solver]\ntolerence = 1e-9\n");
        assert!(config_error(&typo_solver).contains("tolerence"));
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(256))]

        /// The CSV of `--compare` (and of `solver.initial_guess`): arbitrary bytes give columns
        /// of finite, bounded numbers or an error naming the file, never a panic.
        #[test]
        fn compare_csv_of_arbitrary_bytes_never_panics(bytes in proptest::collection::vec(proptest::prelude::any::<u8>(), 0..1024)) {
            let dir = tempfile::tempdir().expect("tempdir");
            let p = dir.path().join("m.csv");
            std::fs::write(&p, &bytes).expect("write");
            match read_columns(&p, &["Z", "u_hat"]) {
                Ok(cols) => {
                    for v in cols.iter().flatten().flatten() {
                        proptest::prop_assert!(v.is_finite() && v.abs() <= MAX_CSV_VALUE);
                    }
                }
                Err(e) => {
                    let names_the_file = format!("{e:#}").contains("m.csv");
                    proptest::prop_assert!(names_the_file);
                }
            }
        }
    }

    #[test]
    fn compare_values_that_cannot_be_a_profile_are_refused() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("m.csv");
        std::fs::write(&p, "Z,u_hat\n0.0,1e308\n").expect("write");
        let e = format!("{:#}", read_columns(&p, &["Z", "u_hat"]).expect_err("1e308"));
        assert!(e.contains("row 2") && e.contains("u_hat"), "{e}");
    }

    #[test]
    fn set_overrides_equal_the_same_keys_in_the_file() {
        let dir = tempfile::tempdir().expect("tempdir");
        let base = dir.path().join("base.toml");
        std::fs::write(&base, GOOD).expect("write");
        let edited = dir.path().join("edited.toml");
        let text = GOOD
            .replace("angle_deg = 23.0", "angle_deg = 24.5")
            .replace("preset = \"table-6.5\"", "preset = \"table-6.5\"\n[rheology.params.beta1]\nm2 = 300.0");
        std::fs::write(&edited, text).expect("write");
        let sets = ["geometry.angle_deg=24.5".to_string(), "rheology.params.beta1.m2=300".to_string()];
        let a: InclineConfig = read_config(&base, &sets).expect("with --set");
        let b: InclineConfig = read_config(&edited, &[]).expect("edited");
        assert_eq!(a, b);
        assert_eq!(a.problem().expect("a"), b.problem().expect("b"));
        let e = read_config::<InclineConfig>(&base, &["geometry.angel_deg=3".to_string()]).expect_err("typo");
        assert!(format!("{e:#}").contains("angel_deg"), "{e:#}");
    }

    #[test]
    fn run_writes_profile_summary_and_plots_and_refuses_unconverged_results() {
        let dir = tempfile::tempdir().expect("tempdir");
        let cfg = dir.path().join("case.toml");
        std::fs::write(&cfg, GOOD).expect("write");
        let compare = dir.path().join("measured.csv");
        std::fs::write(&compare, "Z,v_s,u_hat,T_hat\n0.0,0.55,0.2,\n0.5,0.55,1.2,0.014\n1.0,,1.8,0.004\n")
            .expect("write");
        let out = dir.path().join("out");
        run(Args {
            config: cfg.clone(),
            out: out.clone(),
            compare: Some(compare),
            params: None,
            set: SetArgs::default(),
            force: false,
        })
        .expect("run");
        let csv = std::fs::read_to_string(out.join("profile.csv")).expect("profile.csv");
        assert!(csv.starts_with("Z,v_s,u_hat,T_hat,F1,beta1,beta2,beta3,regime,"), "{}", &csv[..80]);
        assert_eq!(csv.lines().count(), 20);
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).expect("json"))
                .expect("json");
        for key in [
            "converged",
            "iterations",
            "residual_max",
            "residual_scaled",
            "slip_velocity_hat",
            "surface_velocity_hat",
            "wall_seconds",
        ] {
            assert!(s.get(key).is_some(), "summary lacks {key}");
        }
        assert_eq!(s["converged"], true);
        assert!(s["residual_max"].as_f64().unwrap() < 1e-10);
        for f in ["profiles.png", "profiles.svg"] {
            assert!(std::fs::metadata(out.join(f)).expect(f).len() > 1000, "{f}");
        }
        // The same folder, an unconverged solve: no profile.csv/plots, a marked last iterate, an error.
        let capped = format!("{GOOD}\n[solver]\nmax_iterations = 1\ncontinuation = false\n");
        std::fs::write(&cfg, capped).expect("write");
        let err = format!(
            "{:#}",
            run(Args {
                config: cfg,
                out: out.clone(),
                compare: None,
                params: None,
                set: SetArgs::default(),
                force: true
            })
            .unwrap_err()
        );
        assert!(err.contains("no converged solution") && err.contains("max-iterations"), "{err}");
        assert!(!out.join("profile.csv").exists() && !out.join("profiles.png").exists());
        assert!(out.join("unconverged_last_iterate.csv").exists());
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).expect("json"))
                .expect("json");
        assert_eq!(s["converged"], false);
        assert!(s["slip_velocity_hat"].is_null());
    }

    #[test]
    fn a_profile_csv_is_a_valid_initial_guess() {
        let dir = tempfile::tempdir().expect("tempdir");
        let out = dir.path().join("first");
        let cfg = dir.path().join("case.toml");
        std::fs::write(&cfg, GOOD).expect("write");
        run(Args {
            config: cfg.clone(),
            out: out.clone(),
            compare: None,
            params: None,
            set: SetArgs::default(),
            force: false,
        })
        .expect("first run");
        let again = format!("{GOOD}\n[solver]\ninitial_guess = \"first/profile.csv\"\n");
        std::fs::write(&cfg, again).expect("write");
        let out2 = dir.path().join("second");
        run(Args {
            config: cfg,
            out: out2.clone(),
            compare: None,
            params: None,
            set: SetArgs::default(),
            force: false,
        })
        .expect("second run");
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out2.join("summary.json")).expect("json"))
                .expect("json");
        assert_eq!(s["automatic_guess"], false);
        assert!(s["iterations"].as_u64().unwrap() <= 1);
    }

    /// `--params FILE` (e.g. a fitted params.toml) equals the same keys under
    /// `[rheology.params]` given by `--set`, and an unknown key in it is named.
    #[test]
    fn params_file_equals_the_same_keys_set_in_the_config() {
        let dir = tempfile::tempdir().expect("tempdir");
        let cfg = dir.path().join("case.toml");
        std::fs::write(&cfg, GOOD).expect("write");
        let params = dir.path().join("params.toml");
        std::fs::write(&params, "source = \"a test\"\n[beta1]\nm2 = 300.0\n").expect("write");
        let go = |out: &str, params: Option<PathBuf>, set: Vec<String>| {
            run(Args {
                config: cfg.clone(),
                out: dir.path().join(out),
                compare: None,
                params,
                set: SetArgs { set },
                force: false,
            })
        };
        go("a", Some(params.clone()), vec![]).expect("--params");
        go("b", None, vec!["rheology.params.beta1.m2=300".into()]).expect("--set");
        let read = |o: &str| std::fs::read(dir.path().join(o).join("profile.csv")).expect("profile");
        assert_eq!(read("a"), read("b"));
        std::fs::write(&params, "[beta1]\nm22 = 300.0\n").expect("write");
        let e = go("c", Some(params), vec![]).expect_err("unknown key");
        assert!(format!("{e:#}").contains("m22"), "{e:#}");
    }
}
