//! `granflow fit framework POINTS --out DIR`: the extended critical-state framework of thesis
//! Ch. 5 fitted to DEM points (docs/fit-framework.md).
//!
//! Reads a points table (a campaign's `points.csv`, or one typed from the thesis), classifies
//! every point (quasi-static, intermediate, collisional), fits the CSL (Γ, λ, μcs; Eq. 5.1, 5.2),
//! one supercritical state line per γ̇d group and the CIBL (Ω, κ; Eq. 5.3) with standard errors
//! ([`granflow_fit::framework`]), and writes `framework.json`, `points.csv` and the four planes of
//! thesis Figs. 5.2, 5.3, 5.5 and 5.6 (e – log σz, τxz – σz, μ – I, e – T) as PNG and SVG, with
//! the DEM points coloured by γ̇d group, the fitted lines, the kinetic-theory lines of the
//! departure test and, with `--preset`, a model's curves beside them.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use granflow_fit::framework::{
    DEFAULT_GROUP_TOLERANCE, DEFAULT_KINETIC_TOLERANCE, DEFAULT_QUASI_STATIC_INERTIAL_NUMBER, FrameworkFit,
    FrameworkOptions, THESIS_KINETIC, fit_framework, kinetic_normal_stress, kinetic_shear_stress,
};
use granflow_fit::{DemPoint, parse_points_csv_grouped};
use granflow_plot::{Figure, Legend, Marker, Panel, Scale, Series};
use granflow_rheology::{KineticParams, ModelKind, Rheology};
use serde_json::{Value, json};

use crate::output::{CsvTable, Reuse, cell, prepare_out_dir, write_json};
use crate::rheology_args::{ModelArgs, StateRecord, parse_model};

/// Flags of `granflow fit framework`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The points table (a campaign's points.csv; columns void_ratio, sigma_z, tau_xz,
    /// shear_velocity, diameter, density, each with an optional `_err`).
    pub points: PathBuf,
    /// Output folder (created if needed; one that holds anything is refused unless it holds an
    /// earlier `fit framework` run and --force is given).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Replace the earlier run of this command in the output folder (its files only).
    #[arg(long)]
    pub force: bool,
    /// I_qs: points with inertial number I = γ̇d √(ρ/σz) below it are quasi-static (da Cruz et
    /// al. 2005).
    #[arg(long, default_value_t = DEFAULT_QUASI_STATIC_INERTIAL_NUMBER, value_name = "I", allow_negative_numbers = true)]
    pub quasi_static_inertial_number: f64,
    /// A point agrees with kinetic theory when its σz is within a factor (1 + TOL) of the
    /// kinetic-theory σz (and within three standard errors).
    #[arg(long, default_value_t = DEFAULT_KINETIC_TOLERANCE, value_name = "TOL", allow_negative_numbers = true)]
    pub kinetic_tolerance: f64,
    /// Points whose γ̇d exceeds a group's smallest by at most this fraction join the group.
    #[arg(long, default_value_t = DEFAULT_GROUP_TOLERANCE, value_name = "FRACTION", allow_negative_numbers = true)]
    pub group_tolerance: f64,
    /// Form the γ̇d groups (one supercritical state line each) by equal values of this column
    /// instead of by measured γ̇d, e.g. `shear.bottom_velocity` of a campaign whose points at one
    /// prescribed wall velocity have measured γ̇d that differ with e or σz.
    #[arg(long, value_name = "COLUMN")]
    pub group_by: Option<String>,
    /// v_s^m of the kinetic theory of the departure test (thesis Fig. 5.2b, Table 6.1).
    #[arg(long, default_value_t = THESIS_KINETIC.max_solid_fraction, value_name = "VSM", allow_negative_numbers = true)]
    pub max_solid_fraction: f64,
    /// ε of the kinetic theory of the departure test (thesis Fig. 5.2b, Table 6.1).
    #[arg(long, default_value_t = THESIS_KINETIC.restitution, value_name = "EPS", allow_negative_numbers = true)]
    pub restitution: f64,
    /// Draw a model's framework curves (as `granflow framework` does) beside the points: a
    /// preset name (table-6.1 … table-6.6, jop-2006).
    #[arg(long, value_name = "NAME")]
    pub preset: Option<String>,
    /// The model of --preset (default: the preset's own: table-6.1 savage1982, table-6.2
    /// savage1998, table-6.3…6.6 stress-coefficient, jop-2006 mu-i).
    #[arg(long, value_parser = parse_model, value_name = "M", requires = "preset")]
    pub model: Option<ModelKind>,
    /// TOML file whose keys override the preset (as for `granflow framework`).
    #[arg(long, value_name = "FILE.toml", requires = "preset")]
    pub params: Option<PathBuf>,
    /// Override one preset parameter: KEY=VALUE (as for `granflow framework`).
    #[arg(long = "set", value_name = "KEY=VALUE", requires = "preset")]
    pub set: Vec<String>,
    /// Fail (after writing the outputs) when the CSL, the CIBL or a supercritical line could not
    /// be fitted.
    #[arg(long)]
    pub strict: bool,
}

/// Files this command writes (besides the run manifest).
const OWNED: [&str; 3] = ["framework.json", "points.csv", "plane-*"];

/// Runs `granflow fit framework`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let (line, missing) = write_fit(&args)?;
    println!("{line}");
    for (what, why) in &missing {
        eprintln!("not fitted: {what}: {why}");
    }
    if args.strict && !missing.is_empty() {
        bail!("--strict: {} part(s) of the framework could not be fitted (listed above)", missing.len());
    }
    Ok(())
}

/// The model of `--preset`, if given.
fn preset_model(args: &Args, points: &[DemPoint]) -> anyhow::Result<Option<(String, ModelKind, Rheology)>> {
    let Some(name) = &args.preset else { return Ok(None) };
    let kind = match args.model {
        Some(k) => k,
        None => match name.as_str() {
            "table-6.1" => ModelKind::Savage1982,
            "table-6.2" => ModelKind::Savage1998,
            "jop-2006" => ModelKind::MuI,
            _ => ModelKind::StressCoefficient,
        },
    };
    let mean = |f: fn(&DemPoint) -> f64| points.iter().map(f).sum::<f64>() / points.len() as f64;
    let margs = ModelArgs {
        preset: name.clone(),
        params: args.params.clone(),
        set: args.set.clone(),
        density: mean(|p| p.density),
        diameter: mean(|p| p.diameter),
    };
    let set = margs.parameter_set()?;
    let model = margs.build(&set, kind)?;
    Ok(Some((name.clone(), kind, model)))
}

/// Fits and writes every output; returns the report line and the parts not fitted.
pub fn write_fit(args: &Args) -> anyhow::Result<(String, Vec<(String, String)>)> {
    let text = std::fs::read_to_string(&args.points)
        .with_context(|| format!("reading points table {}", args.points.display()))?;
    let points = parse_points_csv_grouped(&text, args.group_by.as_deref())
        .with_context(|| format!("reading {}", args.points.display()))?;
    let options = FrameworkOptions {
        quasi_static_inertial_number: args.quasi_static_inertial_number,
        kinetic: KineticParams { max_solid_fraction: args.max_solid_fraction, restitution: args.restitution },
        kinetic_tolerance: args.kinetic_tolerance,
        group_tolerance: args.group_tolerance,
    };
    let fit =
        fit_framework(&points, &options).with_context(|| format!("fitting {}", args.points.display()))?;
    let model = preset_model(args, &points)?;
    prepare_out_dir(&args.out, "fit framework", &OWNED, Reuse::from_flags(false, args.force)?)?;
    let mut files = vec!["framework.json".to_string(), "points.csv".to_string()];
    write_points_csv(&args.out.join("points.csv"), &points, &fit)?;
    for (stem, panel) in planes(&points, &fit, model.as_ref().map(|m| &m.2)) {
        let mut fig = Figure::new(vec![panel], 1);
        fig.panel_size = (900, 660);
        fig.save(&args.out.join(format!("{stem}.png")), &args.out.join(format!("{stem}.svg")))
            .with_context(|| format!("drawing {stem}"))?;
        files.push(format!("{stem}.png"));
        files.push(format!("{stem}.svg"));
    }
    let missing = fit.not_fitted();
    let summary = summary_json(args, &fit, model.as_ref().map(|m| (m.0.as_str(), m.1)), &files)?;
    write_json(&args.out.join("framework.json"), &summary)?;
    let c = &fit.counts;
    let csl = match fit.csl.fitted() {
        Some(l) => format!(
            "Γ = {:.4} ± {:.4}, λ = {:.4} ± {:.4}, μcs = {:.4} ± {:.4}",
            l.gamma, l.gamma_err, l.lambda, l.lambda_err, l.mu_cs, l.mu_cs_err
        ),
        None => "no CSL".into(),
    };
    let cibl = match fit.cibl.fitted() {
        Some(l) => {
            format!("Ω = {:.4} ± {:.4}, κ = {:.4} ± {:.4}", l.omega, l.omega_err, l.kappa, l.kappa_err)
        }
        None => "no CIBL".into(),
    };
    let line = format!(
        "{} points ({} quasi-static, {} intermediate, {} collisional) in {} γ̇d groups; {csl}; {cibl}; \
         {} supercritical lines; wrote {} files to {}",
        c.points,
        c.quasi_static,
        c.intermediate,
        c.collisional,
        c.groups,
        c.supercritical_lines,
        files.len(),
        args.out.display()
    );
    Ok((line, missing))
}

fn summary_json(
    args: &Args,
    fit: &FrameworkFit,
    model: Option<(&str, ModelKind)>,
    files: &[String],
) -> anyhow::Result<Value> {
    let mut v = serde_json::to_value(fit.report()).context("serialising the fit")?;
    if let Some(m) = v.as_object_mut() {
        m.insert("points_file".into(), json!(args.points.display().to_string()));
        m.insert("model".into(), json!(model.map(|(p, k)| json!({"preset": p, "model": k.name()}))));
        m.insert("files".into(), json!(files));
    }
    Ok(v)
}

/// Header of `points.csv`.
const POINTS_HEADER: [&str; 17] = [
    "point",
    "regime",
    "group",
    "group_shear_velocity",
    "used",
    "void_ratio",
    "sigma_z",
    "tau_xz",
    "shear_velocity",
    "diameter",
    "density",
    "mu",
    "I",
    "inverse_savage",
    "sigma_z_kinetic",
    "kinetic_log_ratio",
    "departs_kinetic_theory",
];

fn write_points_csv(path: &Path, points: &[DemPoint], fit: &FrameworkFit) -> anyhow::Result<()> {
    let mut t = CsvTable::new(POINTS_HEADER)?;
    for (p, c) in points.iter().zip(&fit.points) {
        t.row([
            c.name.clone(),
            c.regime.to_string(),
            c.group.to_string(),
            cell(Some(fit.groups[c.group].shear_velocity)),
            c.used.to_string(),
            cell(Some(p.void_ratio.value)),
            cell(Some(p.sigma_z.value)),
            cell(Some(p.tau_xz.value)),
            cell(Some(p.shear_velocity.value)),
            cell(Some(p.diameter)),
            cell(Some(p.density)),
            cell(Some(c.friction)),
            cell(Some(c.inertial_number)),
            cell(Some(c.inverse_savage_number)),
            cell(c.kinetic.sigma_z_kinetic),
            cell(c.kinetic.log_ratio),
            c.kinetic.departs.to_string(),
        ])?;
    }
    t.save(path)
}

/// Most groups named in a legend (more are drawn unlabelled).
const MAX_LEGEND_GROUPS: usize = 10;

/// Palette index of the black reference lines.
const BLACK: usize = 7;

/// Palette index of group `g` (skipping black).
fn color(g: usize) -> usize {
    let c = g % 9;
    if c >= BLACK { c + 1 } else { c }
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)))
}

fn grid(lo: f64, hi: f64, n: usize, log: bool) -> Vec<f64> {
    (0..=n)
        .map(|k| {
            let t = k as f64 / n as f64;
            if log { lo * (hi / lo).powf(t) } else { lo + (hi - lo) * t }
        })
        .collect()
}

/// The four planes: (file stem, panel).
fn planes(points: &[DemPoint], fit: &FrameworkFit, model: Option<&Rheology>) -> Vec<(&'static str, Panel)> {
    let log_x = |p: Panel| p.with_scales(Scale::Log10, Scale::Linear);
    let legend = if fit.groups.len() <= MAX_LEGEND_GROUPS { Legend::UpperRight } else { Legend::Hidden };
    let mut sig = log_x(Panel::new(
        "(a) e – σz: CSL, supercritical lines, kinetic theory, CIBL (Fig. 5.2)",
        "vertical normal stress σz (Pa)",
        "void ratio e",
    ))
    .with_legend(legend);
    let mut tau = Panel::new(
        "(b) τxz – σz: CSL and supercritical states (Fig. 5.3)",
        "σz (Pa)",
        "shear stress τxz (Pa)",
    )
    .with_scales(Scale::Log10, Scale::Log10)
    .with_legend(Legend::LowerRight);
    let mut mu = log_x(Panel::new("(c) μ – I (Fig. 5.5)", "inertial number I = γ̇d √(ρ/σz)", "μ = τxz/σz"))
        .with_legend(Legend::UpperLeft);
    let has_t = points.iter().any(|p| p.granular_temperature.is_some());
    let mut temp = log_x(Panel::new(
        if has_t {
            "(d) e – T (Fig. 5.6)"
        } else {
            "(d) e – T (Fig. 5.6): the table has no granular_temperature"
        },
        "granular temperature T (m²/s²)",
        "void ratio e",
    ))
    .with_legend(Legend::Hidden);
    let (e_lo, e_hi) = range(points.iter().map(|p| p.void_ratio.value));
    let (s_lo, s_hi) = range(points.iter().map(|p| p.sigma_z.value));
    let kt = fit.options.kinetic;
    for (g, group) in fit.groups.iter().enumerate() {
        let c = color(g);
        let label = format!("γ̇d = {:.4} m/s ({} pts)", group.shear_velocity, group.points.len());
        let pts = |f: &dyn Fn(&DemPoint) -> Option<(f64, f64)>| -> Vec<(f64, f64)> {
            group.points.iter().filter_map(|&i| f(&points[i])).collect()
        };
        sig.push(
            Series::points(label.clone(), pts(&|p| Some((p.sigma_z.value, p.void_ratio.value))))
                .with_color(c),
        );
        tau.push(Series::points("", pts(&|p| Some((p.sigma_z.value, p.tau_xz.value)))).with_color(c));
        mu.push(Series::points("", pts(&|p| Some((p.inertial_number(), p.friction())))).with_color(c));
        temp.push(
            Series::points("", pts(&|p| p.granular_temperature.map(|t| (t.value, p.void_ratio.value))))
                .with_color(c),
        );
        if let Some(line) = group.line.fitted() {
            let (a, b) = line.sigma_z_range;
            let xs = grid(a, b, 20, true);
            let on_line =
                xs.iter().map(|&s| (s, line.void_ratio(s))).filter(|&(_, e)| e >= e_lo && e <= e_hi);
            sig.push(Series::line("", on_line.collect()).with_color(c));
        }
        // The kinetic-theory line of the group (Lun et al. 1984; dashed blue in Fig. 5.2b).
        let gd = group.shear_velocity;
        if gd > 0.0 && e_lo < e_hi && kt.validate().is_ok() {
            let es = grid(e_lo.max(kt.min_void_ratio() + 0.005), e_hi, 100, false);
            let states: Vec<(f64, f64, f64)> = es
                .iter()
                .map(|&e| {
                    (
                        e,
                        kinetic_normal_stress(&kt, e, gd, group.density),
                        kinetic_shear_stress(&kt, e, gd, group.density),
                    )
                })
                .filter(|&(_, s, _)| s >= s_lo / 3.0 && s <= s_hi * 3.0)
                .collect();
            sig.push(
                Series::line(
                    if g == 0 { "Lun et al. (1984) kinetic theory, each γ̇d (dotted)" } else { "" },
                    states.iter().map(|&(e, s, _)| (s, e)).collect(),
                )
                .with_marker(Marker::Dotted)
                .with_color(c),
            );
            tau.push(
                Series::line("", states.iter().map(|&(_, s, t)| (s, t)).collect())
                    .with_marker(Marker::Dotted)
                    .with_color(c),
            );
            let mu_kt: Vec<(f64, f64)> =
                states.iter().map(|&(_, s, t)| (gd * (group.density / s).sqrt(), t / s)).collect();
            mu.push(Series::line("", mu_kt).with_marker(Marker::Dotted).with_color(c));
        }
        if let Some(m) = model {
            let e_range = range(group.points.iter().map(|&i| points[i].void_ratio.value));
            let window = (e_range, (s_lo / 3.0, s_hi * 3.0));
            let material = (gd, group.density, points[group.points[0]].diameter);
            model_curves(m, material, window, c, g == 0, [&mut sig, &mut tau, &mut mu, &mut temp]);
        }
    }
    if let Some(csl) = fit.csl.fitted() {
        let (a, b) = csl.void_ratio_line.sigma_z_range;
        let xs = grid(a / 2.0, b * 2.0, 40, true);
        let label = format!("CSL: Γ = {:.3}, λ = {:.4}, μcs = {:.3}", csl.gamma, csl.lambda, csl.mu_cs);
        let on_csl: Vec<(f64, f64)> = xs.iter().map(|&s| (s, csl.gamma - csl.lambda * s.log10())).collect();
        sig.push(Series::line(label, on_csl).with_marker(Marker::Dashed).with_color(BLACK));
        let friction: Vec<(f64, f64)> = xs.iter().map(|&s| (s, csl.mu_cs * s)).collect();
        tau.push(Series::line("CSL τxz = μcs σz", friction).with_marker(Marker::Dashed).with_color(BLACK));
        let (i_lo, i_hi) = range(fit.points.iter().map(|p| p.inertial_number).filter(|&i| i > 0.0));
        if i_lo < i_hi {
            mu.push(
                Series::line("μcs", vec![(i_lo, csl.mu_cs), (i_hi, csl.mu_cs)])
                    .with_marker(Marker::Dashed)
                    .with_color(BLACK),
            );
        }
    }
    if !fit.boundary_points.is_empty() {
        let bps: Vec<(f64, f64)> = fit.boundary_points.iter().map(|b| (b.sigma_z, b.void_ratio)).collect();
        sig.push(Series::points("CIBL points", bps).with_color(BLACK));
    }
    if let Some(cibl) = fit.cibl.fitted() {
        let xs = grid(s_lo / 2.0, s_hi * 2.0, 40, true);
        let label = format!("CIBL: Ω = {:.3}, κ = {:.4}", cibl.omega, cibl.kappa);
        let pts: Vec<(f64, f64)> = xs.iter().map(|&s| (s, cibl.omega + cibl.kappa * s.log10())).collect();
        sig.push(Series::line(label, pts).with_marker(Marker::Dotted).with_color(BLACK));
    }
    vec![("plane-e-sigma", sig), ("plane-tau-sigma", tau), ("plane-mu-i", mu), ("plane-e-t", temp)]
}

/// A model's curves at one γ̇d (thin lines in the group's colour), as `granflow framework` draws
/// them, at (γ̇d, ρ, d), over the void ratios of the group's points and within the window of σz.
fn model_curves(
    model: &Rheology,
    (gd, density, diameter): (f64, f64, f64),
    ((e_lo, e_hi), (s_lo, s_hi)): ((f64, f64), (f64, f64)),
    c: usize,
    labelled: bool,
    panels: [&mut Panel; 4],
) {
    if !(gd > 0.0 && e_lo < e_hi) {
        return;
    }
    let recs: Vec<StateRecord> = grid(e_lo, e_hi, 100, false)
        .iter()
        .map(|&e| StateRecord::evaluate(model, e, gd, density, diameter))
        .collect();
    let line = |f: &dyn Fn(&StateRecord) -> Option<(f64, f64)>| -> Vec<(f64, f64)> {
        let inside = |r: &StateRecord| r.sigma_z.is_some_and(|s| s >= s_lo && s <= s_hi);
        recs.iter().map(|r| f(r).filter(|_| inside(r)).unwrap_or((f64::NAN, f64::NAN))).collect()
    };
    let [sig, tau, mu, temp] = panels;
    let label = if labelled { format!("model {} (thin)", model.kind()) } else { String::new() };
    sig.push(
        Series::line(label, line(&|r| r.sigma_z.map(|s| (s, r.e))))
            .with_marker(Marker::ThinLine)
            .with_color(c),
    );
    tau.push(
        Series::line("", line(&|r| r.sigma_z.zip(r.tau_xz))).with_marker(Marker::ThinLine).with_color(c),
    );
    mu.push(
        Series::line("", line(&|r| r.inertial_number.zip(r.mu))).with_marker(Marker::ThinLine).with_color(c),
    );
    temp.push(
        Series::line("", line(&|r| r.temperature.map(|t| (t, r.e))))
            .with_marker(Marker::ThinLine)
            .with_color(c),
    );
}
