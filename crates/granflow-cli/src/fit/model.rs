//! `granflow fit model POINTS --model M --out DIR`: a constitutive model's parameters fitted to
//! DEM points by weighted nonlinear least squares (docs/fit-model.md; the computation is
//! `granflow_fit::calibrate`).
//!
//! Writes `fit.json` (parameters with standard errors, correlations, RMS errors of the fit and of
//! the reference set, every start), `residuals.csv` (one row a point), `params.toml` (the fitted
//! parameters as a `--params` file of `granflow state|framework|incline|relevance`) and
//! `fit-model.png`/`.svg` (model against DEM).

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::{Context, bail};
use granflow_fit::calibrate::{
    Calibration, FitOptions, ParameterChoice, calibrate, default_preset, params_patch,
};
use granflow_fit::{DemPoint, parse_points_csv};
use granflow_plot::{Figure, Legend, Marker, Panel, Scale, Series};
use granflow_rheology::presets::{PRESET_NAMES, preset};
use granflow_rheology::{ModelKind, ParameterPatch, ParameterSet, Rheology};
use serde::Serialize;

use crate::output::{CsvTable, Reuse, atomic_write, cell, prepare_out_dir, write_json};
use crate::rheology_args::parse_model;
use crate::settings::read_config;

/// Files this command owns in its output folder.
const OWNED: &[&str] = &["fit.json", "residuals.csv", "params.toml", "fit-model.png", "fit-model.svg"];

/// Flags of `granflow fit model`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The points table (a campaign's points.csv, or any CSV with the columns void_ratio,
    /// sigma_z, tau_xz, shear_velocity, diameter, density and optionally their _err).
    pub points: PathBuf,
    /// Model: stress-coefficient, savage1982, savage1998, louge2003, mu-i.
    #[arg(long, value_parser = parse_model)]
    pub model: ModelKind,
    /// Preset of the start values and of the reference set the fit is compared with (default:
    /// table-6.3 for stress-coefficient, table-6.1 for savage1982 and louge2003, table-6.2 for
    /// savage1998, jop-2006 for mu-i).
    #[arg(long, value_name = "NAME")]
    pub preset: Option<String>,
    /// TOML file of start values overriding the preset (the --params format of `granflow state`,
    /// e.g. the params.toml of `granflow fit framework` or of an earlier fit). The reference
    /// stays the preset.
    #[arg(long, value_name = "FILE.toml")]
    pub params: Option<PathBuf>,
    /// Fix a parameter: KEY=VALUE, or KEY to fix it at its start value (keys as in a --params
    /// file: critical_state.gamma, beta1.m2, restitution, …). Repeatable.
    #[arg(long = "fix", value_name = "KEY[=VALUE]")]
    pub fix: Vec<String>,
    /// Free a parameter the model fixes by default (e.g. critical_state.lambda, beta1.m1).
    /// Repeatable.
    #[arg(long = "free", value_name = "KEY")]
    pub free: Vec<String>,
    /// Bounds of a free parameter: KEY=LOWER:UPPER (within its physical range). Repeatable.
    #[arg(long = "bound", value_name = "KEY=LO:HI")]
    pub bound: Vec<String>,
    /// Reference set compared with the fit on the same points: a preset name, or `none`
    /// (default: the --preset).
    #[arg(long, value_name = "NAME")]
    pub reference: Option<String>,
    /// Random starts (fixed seed) beyond the start set and the other presets.
    #[arg(long, default_value_t = 4)]
    pub random_starts: usize,
    /// Seed of the random starts.
    #[arg(long, default_value_t = 2024)]
    pub seed: u64,
    /// Relative error floor added in quadrature to every point's standard errors (DEM
    /// reproducibility; keeps points without _err columns finite in weight).
    #[arg(long, default_value_t = 0.01, allow_negative_numbers = true)]
    pub error_floor: f64,
    /// Also fit points whose drift test found no steady state (skipped by default).
    #[arg(long)]
    pub include_unsteady: bool,
    /// What is compared: `stresses` (ln σz and ln τxz at the measured e and γ̇d) or
    /// `void-ratio-friction` (e and ln μ at the measured σz and γ̇d, for stress-controlled points
    /// whose e hardly moves with σz; docs/fit-model.md).
    #[arg(long, value_enum, default_value = "stresses")]
    pub formulation: FormulationArg,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Replace an earlier `granflow fit model` run in --out.
    #[arg(long)]
    pub force: bool,
}

fn named_preset(name: &str, flag: &str) -> anyhow::Result<ParameterSet> {
    preset(name).with_context(|| {
        format!("{flag}: unknown preset `{name}`; valid presets: {}", PRESET_NAMES.join(", "))
    })
}

fn parse_number(flag: &str, text: &str, s: &str) -> anyhow::Result<f64> {
    let v: f64 = s.trim().parse().with_context(|| format!("{flag} {text}: `{s}` is not a number"))?;
    if !v.is_finite() {
        bail!("{flag} {text}: {v} is not finite");
    }
    Ok(v)
}

/// `--formulation`.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum FormulationArg {
    /// ln σz and ln τxz at the measured e and γ̇d.
    Stresses,
    /// e and ln μ at the measured σz and γ̇d.
    VoidRatioFriction,
}

/// The fit options of the flags.
fn options(args: &Args) -> anyhow::Result<FitOptions> {
    let mut o = FitOptions {
        formulation: match args.formulation {
            FormulationArg::Stresses => granflow_fit::calibrate::Formulation::Stresses,
            FormulationArg::VoidRatioFriction => granflow_fit::calibrate::Formulation::VoidRatioFriction,
        },
        random_starts: args.random_starts,
        seed: args.seed,
        relative_error_floor: args.error_floor,
        freed: args.free.clone(),
        ..FitOptions::default()
    };
    for f in &args.fix {
        o.fixed.push(match f.split_once('=') {
            Some((k, v)) => (k.trim().to_string(), Some(parse_number("--fix", f, v)?)),
            None => (f.trim().to_string(), None),
        });
    }
    for b in &args.bound {
        let Some((k, range)) = b.split_once('=') else { bail!("--bound {b}: expected KEY=LOWER:UPPER") };
        let Some((lo, hi)) = range.split_once(':') else { bail!("--bound {b}: expected KEY=LOWER:UPPER") };
        o.bounds.push((
            k.trim().to_string(),
            parse_number("--bound", b, lo)?,
            parse_number("--bound", b, hi)?,
        ));
    }
    Ok(o)
}

/// `fit.json`.
#[derive(Serialize)]
struct Summary<'a> {
    command: &'static str,
    points_file: String,
    model: &'static str,
    preset: &'a str,
    params: Option<String>,
    skipped_unsteady_points: Vec<String>,
    relative_error_floor: f64,
    #[serde(flatten)]
    calibration: &'a Calibration,
    files: &'a [&'a str],
}

/// Runs `granflow fit model`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let kind = args.model;
    let preset_name = args.preset.clone().unwrap_or_else(|| default_preset(kind).to_string());
    let mut start = named_preset(&preset_name, "--preset")?;
    if let Some(path) = &args.params {
        let patch: ParameterPatch = read_config(path, &[])?;
        patch.apply(&mut start, &preset_name).with_context(|| format!("applying {}", path.display()))?;
    }
    let reference_name = args.reference.clone().unwrap_or_else(|| preset_name.clone());
    let reference = match reference_name.as_str() {
        "none" => None,
        name => Some((name.to_string(), named_preset(name, "--reference")?)),
    };
    if let Some((name, set)) = &reference {
        set.build(kind).with_context(|| format!("--reference {name} does not build model {kind}"))?;
    }
    let options = options(&args)?;
    let choice = ParameterChoice::new(kind, &start, &options)
        .with_context(|| format!("choosing the parameters of {kind} (start: preset {preset_name})"))?;

    let text = std::fs::read_to_string(&args.points)
        .with_context(|| format!("reading points table {}", args.points.display()))?;
    let all = parse_points_csv(&text).with_context(|| format!("reading {}", args.points.display()))?;
    let (points, unsteady): (Vec<DemPoint>, Vec<DemPoint>) =
        all.into_iter().partition(|p| p.steady_state_found || args.include_unsteady);
    if !unsteady.is_empty() {
        eprintln!(
            "skipping {} point(s) without a steady state ({}); --include-unsteady fits them too",
            unsteady.len(),
            unsteady.iter().map(|p| p.name.as_str()).collect::<Vec<_>>().join(", ")
        );
    }

    let fit = calibrate(&points, &choice, reference.as_ref().map(|(n, s)| (n.as_str(), s)), &options)
        .with_context(|| format!("fitting {kind} to {}", args.points.display()))?;

    prepare_out_dir(&args.out, "fit model", OWNED, Reuse::from_flags(false, args.force)?)?;
    let source = format!(
        "granflow fit model --model {kind} of {} (start: preset {preset_name})",
        args.points.display()
    );
    let patch = params_patch(kind, &fit.parameter_set, source);
    let mut toml_text = format!(
        "# {kind} parameters fitted by `granflow fit model` to {}.\n# Use: granflow state --model {kind} \
         --preset {preset_name} --params params.toml …\n",
        args.points.display()
    );
    toml_text.push_str(&toml::to_string(&patch).context("serialising params.toml")?);
    atomic_write(&args.out.join("params.toml"), toml_text.as_bytes())?;

    write_residuals(&fit, &args.out.join("residuals.csv"))?;
    let fitted = fit.parameter_set.build(kind)?;
    let reference_model = reference.as_ref().map(|(_, s)| s.build(kind)).transpose()?;
    figure(&fit, &points, &fitted, reference_model.as_ref(), reference.as_ref().map(|r| r.0.as_str()))
        .save(&args.out.join("fit-model.png"), &args.out.join("fit-model.svg"))
        .context("drawing fit-model.png/.svg")?;
    let summary = Summary {
        command: "fit model",
        points_file: args.points.display().to_string(),
        model: kind.name(),
        preset: &preset_name,
        params: args.params.as_ref().map(|p| p.display().to_string()),
        skipped_unsteady_points: unsteady.iter().map(|p| p.name.clone()).collect(),
        relative_error_floor: args.error_floor,
        calibration: &fit,
        files: OWNED,
    };
    write_json(&args.out.join("fit.json"), &summary)?;
    print_report(&fit);
    Ok(())
}

fn print_report(fit: &Calibration) {
    println!("{} fitted to {} points ({} free parameters):", fit.model, fit.points, fit.free_parameters);
    for p in &fit.parameters {
        let se = p.standard_error.map_or_else(|| "—".to_string(), |s| format!("{s:.3e}"));
        let tag = if !p.free {
            " (fixed)"
        } else if p.at_bound {
            " (at bound)"
        } else {
            ""
        };
        println!("  {:32} {:>12.6} ± {se}{tag}", p.key, p.value);
    }
    let line = |name: &str, e: &granflow_fit::calibrate::ErrorSummary| {
        println!(
            "  RMS relative error {name}: σz {:.4}, τxz {:.4}, μ {:.4} ({} points{})",
            e.rms_relative_error_sigma_z,
            e.rms_relative_error_tau_xz,
            e.rms_relative_error_friction,
            e.evaluated_points,
            if e.failed_points.is_empty() {
                String::new()
            } else {
                format!(", {} without a state", e.failed_points.len())
            }
        );
        println!(
            "    at the measured σz and γ̇d: RMS error of e {:.4}, relative of μ {:.4} ({} points)",
            e.rms_error_void_ratio, e.rms_relative_error_friction_at_stress, e.evaluated_points_at_stress
        );
    };
    line("fit", &fit.fit);
    if let (Some(name), Some(r)) = (&fit.reference_name, &fit.reference) {
        line(name, r);
    }
    for n in &fit.notes {
        println!("  note: {n}");
    }
}

const RESIDUAL_HEADER: [&str; 17] = [
    "point",
    "void_ratio",
    "shear_velocity",
    "inverse_savage",
    "sigma_z",
    "sigma_z_model",
    "sigma_z_rel_error",
    "sigma_z_norm_residual",
    "sigma_z_log_sd",
    "tau_xz",
    "tau_xz_model",
    "tau_xz_rel_error",
    "tau_xz_norm_residual",
    "tau_xz_log_sd",
    "reference_sigma_z",
    "reference_tau_xz",
    "note",
];

fn write_residuals(fit: &Calibration, path: &std::path::Path) -> anyhow::Result<()> {
    let mut t = CsvTable::new(RESIDUAL_HEADER)?;
    for r in &fit.point_residuals {
        t.row([
            r.name.clone(),
            cell(Some(r.void_ratio)),
            cell(Some(r.shear_velocity)),
            cell(Some(r.inverse_savage)),
            cell(Some(r.sigma_z)),
            cell(r.sigma_z_model),
            cell(r.sigma_z_relative_error),
            cell(r.sigma_z_normalized_residual),
            cell(Some(r.sigma_z_log_sd)),
            cell(Some(r.tau_xz)),
            cell(r.tau_xz_model),
            cell(r.tau_xz_relative_error),
            cell(r.tau_xz_normalized_residual),
            cell(Some(r.tau_xz_log_sd)),
            cell(r.reference_sigma_z),
            cell(r.reference_tau_xz),
            r.note.clone().unwrap_or_default(),
        ])?;
    }
    t.save(path)
}

/// Distinct shear velocities of the points (to 3 significant digits), if at most 5.
fn velocity_groups(points: &[DemPoint]) -> Option<Vec<f64>> {
    let mut groups: BTreeMap<i64, f64> = BTreeMap::new();
    for p in points {
        let v = p.shear_velocity.value;
        let key = format!("{v:.2e}").parse::<f64>().map(|x| (x * 1e9) as i64).unwrap_or(0);
        groups.entry(key).or_insert(v);
    }
    (groups.len() <= 5).then(|| groups.into_values().collect())
}

/// σz and τxz against e (with model curves at each γ̇d if the points have few), μ against Sa⁻¹,
/// and model against DEM.
fn figure(
    fit: &Calibration,
    points: &[DemPoint],
    fitted: &Rheology,
    reference: Option<&Rheology>,
    reference_name: Option<&str>,
) -> Figure {
    let res = &fit.point_residuals;
    let dem = |f: &dyn Fn(&granflow_fit::calibrate::PointResidual) -> (f64, f64)| {
        res.iter().map(f).collect::<Vec<_>>()
    };
    let opt = |f: &dyn Fn(&granflow_fit::calibrate::PointResidual) -> Option<(f64, f64)>| {
        res.iter().filter_map(f).collect::<Vec<_>>()
    };
    let ref_label = format!("reference {}", reference_name.unwrap_or(""));
    let mut sig = Panel::new("vertical normal stress", "void ratio e", "σz (Pa)")
        .with_scales(Scale::Linear, Scale::Log10);
    let mut tau =
        Panel::new("shear stress", "void ratio e", "τxz (Pa)").with_scales(Scale::Linear, Scale::Log10);
    sig.push(Series::points("DEM", dem(&|r| (r.void_ratio, r.sigma_z))).with_color(0));
    tau.push(Series::points("DEM", dem(&|r| (r.void_ratio, r.tau_xz))).with_color(0));
    sig.push(
        Series::points("fit at the points", opt(&|r| r.sigma_z_model.map(|s| (r.void_ratio, s))))
            .with_marker(Marker::Points)
            .with_color(1),
    );
    tau.push(
        Series::points("fit at the points", opt(&|r| r.tau_xz_model.map(|s| (r.void_ratio, s))))
            .with_color(1),
    );
    if reference.is_some() {
        sig.push(
            Series::points(ref_label.clone(), opt(&|r| r.reference_sigma_z.map(|s| (r.void_ratio, s))))
                .with_color(2),
        );
        tau.push(
            Series::points(ref_label.clone(), opt(&|r| r.reference_tau_xz.map(|s| (r.void_ratio, s))))
                .with_color(2),
        );
    }
    if let Some(groups) = velocity_groups(points) {
        let (lo, hi) = points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.void_ratio.value), b.max(p.void_ratio.value))
        });
        let density = points.first().map_or(1.0, |p| p.density);
        for (i, &gd) in groups.iter().enumerate() {
            let curve: Vec<(f64, f64, f64)> = (0..=120)
                .map(|k| lo + (hi - lo) * k as f64 / 120.0)
                .map(|e| match fitted.state(e, gd, density) {
                    Ok(s) => (e, s.sigma_z, s.tau_xz),
                    Err(_) => (e, f64::NAN, f64::NAN),
                })
                .collect();
            let label = format!("fit, γ̇d = {gd:.3} m/s");
            sig.push(
                Series::line(label.clone(), curve.iter().map(|c| (c.0, c.1)).collect()).with_color(3 + i),
            );
            tau.push(Series::line(label, curve.iter().map(|c| (c.0, c.2)).collect()).with_color(3 + i));
        }
    }
    let mut mu = Panel::new("friction coefficient", "Sa⁻¹ = σz/(ρ(γ̇d)²)", "μ = τxz/σz")
        .with_scales(Scale::Log10, Scale::Linear)
        .with_legend(Legend::UpperRight);
    mu.push(Series::points("DEM", dem(&|r| (r.inverse_savage, r.tau_xz / r.sigma_z))).with_color(0));
    mu.push(
        Series::points("fit", opt(&|r| Some((r.inverse_savage, r.tau_xz_model? / r.sigma_z_model?))))
            .with_color(1),
    );
    if reference.is_some() {
        mu.push(
            Series::points(
                ref_label,
                opt(&|r| Some((r.inverse_savage, r.reference_tau_xz? / r.reference_sigma_z?))),
            )
            .with_color(2),
        );
    }
    let mut parity = Panel::new("model against DEM", "DEM stress (Pa)", "fitted model stress (Pa)")
        .with_scales(Scale::Log10, Scale::Log10)
        .with_legend(Legend::UpperLeft);
    parity.push(Series::points("σz", opt(&|r| r.sigma_z_model.map(|m| (r.sigma_z, m)))).with_color(0));
    parity.push(Series::points("τxz", opt(&|r| r.tau_xz_model.map(|m| (r.tau_xz, m)))).with_color(1));
    let (lo, hi) = res.iter().fold((f64::INFINITY, 0.0f64), |(a, b), r| {
        (a.min(r.tau_xz.min(r.sigma_z)), b.max(r.sigma_z.max(r.tau_xz)))
    });
    if lo.is_finite() && hi > lo {
        parity.push(
            Series::line("model = DEM", vec![(lo, lo), (hi, hi)]).with_marker(Marker::Dashed).with_color(7),
        );
    }
    Figure::new(vec![sig, tau, mu, parity], 2)
}
