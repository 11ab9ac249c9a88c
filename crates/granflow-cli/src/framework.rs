//! `granflow framework`: the four planes of the extended critical-state framework (thesis Ch. 5,
//! Figs. 6.1–6.3 and 6.7) for one or more models: `framework.csv`, `framework.json` and one
//! figure per model (`framework-MODEL.png` / `.svg`) with the planes e–log σz (with the CSL and
//! the CIBL), e–log τxz, μ–I and e–T, one line per γ̇d.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use granflow_plot::{Figure, Legend, Marker, Panel, Scale, Series};
use granflow_rheology::{ModelKind, ParameterSet, Rheology};
use serde::Serialize;

use crate::output::{CsvTable, Reuse, prepare_out_dir, write_json};
use crate::rheology_args::{CSV_HEADER, ModelArgs, StateRecord, csv_cells, parse_model, positive};

/// Flags of `granflow framework`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Models, comma-separated: savage1982, savage1998, louge2003, stress-coefficient, mu-i.
    #[arg(long, value_parser = parse_model, value_delimiter = ',', required = true, value_name = "M[,M2…]")]
    pub model: Vec<ModelKind>,
    #[command(flatten)]
    pub params: ModelArgs,
    /// Void ratios: START:END:STEP (END included when on the grid), or a comma-separated list.
    #[arg(long, value_name = "START:END:STEP", allow_hyphen_values = true)]
    pub void_ratio: String,
    /// Characteristic shear velocities γ̇d in m/s, comma-separated (each > 0).
    #[arg(
        long,
        value_delimiter = ',',
        required = true,
        value_name = "GD[,GD2…]",
        allow_negative_numbers = true
    )]
    pub shear_velocity: Vec<f64>,
    /// Output folder (created if needed; one that holds anything is refused unless it holds an
    /// earlier framework run and --force is given).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Replace the earlier run of this command in the output folder (its files only).
    #[arg(long)]
    pub force: bool,
}

/// Most rows one framework may have (void ratios × shear velocities × models).
pub const MAX_FRAMEWORK_ROWS: usize = 1_000_000;

/// Largest void ratio accepted (solid fraction 1 %: far beyond any granular state).
pub const MAX_VOID_RATIO: f64 = 100.0;

/// Parses `START:END:STEP` (inclusive of END up to rounding) or `E1,E2,…`.
///
/// Grid points are START + k·STEP rounded to the decimals written in the flag, so that
/// `0.60:1.30:0.01` gives exactly 0.6, 0.61, …, 1.3.
pub fn parse_void_ratios(spec: &str) -> anyhow::Result<Vec<f64>> {
    let num = |s: &str| -> anyhow::Result<f64> {
        let v: f64 = s.trim().parse().with_context(|| format!("--void-ratio: `{s}` is not a number"))?;
        if !v.is_finite() {
            bail!("--void-ratio: `{s}` is not finite");
        }
        Ok(v)
    };
    let void_ratio = |s: &str| -> anyhow::Result<f64> {
        let v = num(s)?;
        if !(v > 0.0 && v <= MAX_VOID_RATIO) {
            bail!("--void-ratio: {v} is outside its valid range (0, {MAX_VOID_RATIO}]");
        }
        Ok(v)
    };
    let parts: Vec<&str> = spec.split(':').collect();
    match parts.as_slice() {
        [start, end, step] => {
            let (a, b, h) = (void_ratio(start)?, void_ratio(end)?, num(step)?);
            if h <= 0.0 {
                bail!("--void-ratio: STEP = {h} is outside its valid range (0, ∞)");
            }
            if b < a {
                bail!("--void-ratio: END = {b} is below START = {a}");
            }
            // Counted in floating point first: a tiny step must not wrap an integer.
            let points = ((b - a) / h + 1e-9).floor() + 1.0;
            if points > MAX_FRAMEWORK_ROWS as f64 {
                bail!("--void-ratio: {points:.4e} points is more than the {MAX_FRAMEWORK_ROWS} allowed");
            }
            let n = points as usize - 1;
            let decimals = [*start, *end, *step]
                .iter()
                .map(|s| s.trim().split_once('.').map_or(0, |(_, f)| f.len()))
                .max()
                .unwrap_or(0)
                .min(15) as i32;
            let scale = 10f64.powi(decimals);
            Ok((0..=n).map(|k| ((a + k as f64 * h) * scale).round() / scale).collect())
        }
        [list] => list.split(',').map(void_ratio).collect(),
        _ => bail!("--void-ratio: expected START:END:STEP or a comma-separated list, got `{spec}`"),
    }
}

/// The JSON summary written beside the CSV.
#[derive(Serialize)]
struct Summary<'a> {
    models: Vec<&'static str>,
    preset: &'a str,
    parameters: &'a ParameterSet,
    density: f64,
    diameter: f64,
    void_ratios: VoidRatioSummary,
    shear_velocities: &'a [f64],
    shear_rates: Vec<f64>,
    rows: usize,
    invalid_rows: usize,
    flagged_rows: usize,
    files: Vec<String>,
}

#[derive(Serialize)]
struct VoidRatioSummary {
    spec: String,
    count: usize,
    min: f64,
    max: f64,
}

/// Runs `granflow framework`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let summary = write_framework(&args)?;
    println!("{summary}");
    Ok(())
}

/// Writes every output file; returns the one-line report printed on success.
pub fn write_framework(args: &Args) -> anyhow::Result<String> {
    let p = &args.params;
    p.check_material()?;
    for &gd in &args.shear_velocity {
        positive("--shear-velocity", gd, "m/s")?;
    }
    let es = parse_void_ratios(&args.void_ratio)?;
    if es.is_empty() {
        bail!("--void-ratio gives no void ratio");
    }
    let total = es.len() as f64 * args.shear_velocity.len() as f64 * args.model.len() as f64;
    if total > MAX_FRAMEWORK_ROWS as f64 {
        bail!(
            "{total} rows ({} void ratios × {} shear velocities × {} models) is more than the {MAX_FRAMEWORK_ROWS} a framework may have",
            es.len(),
            args.shear_velocity.len(),
            args.model.len()
        );
    }
    let set = p.parameter_set()?;
    let mut models = Vec::new();
    for &kind in &args.model {
        if !models.iter().any(|(k, _)| *k == kind) {
            models.push((kind, p.build(&set, kind)?));
        }
    }
    prepare_out_dir(&args.out, "framework", &["framework*"], Reuse::from_flags(false, args.force)?)?;
    let (rho, d) = (p.density, p.diameter);
    let mut table = CsvTable::new(CSV_HEADER)?;
    let mut files = vec!["framework.csv".to_string(), "framework.json".to_string()];
    let (mut rows, mut invalid, mut flagged) = (0, 0, 0);
    for (kind, model) in &models {
        // records[i][j]: shear velocity i, void ratio j.
        let records: Vec<Vec<StateRecord>> = args
            .shear_velocity
            .iter()
            .map(|&gd| es.iter().map(|&e| StateRecord::evaluate(model, e, gd, rho, d)).collect())
            .collect();
        for rec in records.iter().flatten() {
            table.row(csv_cells(rec))?;
            rows += 1;
            invalid += usize::from(!rec.is_valid());
            flagged += usize::from(rec.flags > 0);
        }
        let stem = format!("framework-{}", kind.name());
        let figure = figure(*kind, model, &set, &records, &args.shear_velocity);
        figure
            .save(&args.out.join(format!("{stem}.png")), &args.out.join(format!("{stem}.svg")))
            .with_context(|| format!("drawing the figure of {kind}"))?;
        files.push(format!("{stem}.png"));
        files.push(format!("{stem}.svg"));
    }
    table.save(&args.out.join("framework.csv"))?;
    let summary = Summary {
        models: models.iter().map(|(k, _)| k.name()).collect(),
        preset: &p.preset,
        parameters: &set,
        density: rho,
        diameter: d,
        void_ratios: VoidRatioSummary {
            spec: args.void_ratio.clone(),
            count: es.len(),
            min: es.iter().copied().fold(f64::INFINITY, f64::min),
            max: es.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        },
        shear_velocities: &args.shear_velocity,
        shear_rates: args.shear_velocity.iter().map(|gd| gd / d).collect(),
        rows,
        invalid_rows: invalid,
        flagged_rows: flagged,
        files: files.clone(),
    };
    write_json(&args.out.join("framework.json"), &summary)?;
    Ok(format!(
        "wrote {} rows ({invalid} invalid states, {flagged} flagged e_cs < e_m) and {} files to {}",
        rows,
        files.len(),
        display(&args.out)
    ))
}

fn display(p: &Path) -> String {
    p.display().to_string()
}

/// Label of a shear-velocity line.
fn gd_label(gd: f64) -> String {
    format!("γ̇d = {gd} m/s")
}

/// The points of one line: (x, y) per record, with a gap (NaN) where the state is invalid and
/// across the model's discontinuities (e* of the stress-coefficient model), so no false segment
/// joins the two sides of a jump.
fn line_points(
    recs: &[StateRecord],
    breaks: &[f64],
    f: impl Fn(&StateRecord) -> Option<(f64, f64)>,
) -> Vec<(f64, f64)> {
    let mut pts = Vec::with_capacity(recs.len() + breaks.len());
    for (i, r) in recs.iter().enumerate() {
        if i > 0 && breaks.iter().any(|&b| (recs[i - 1].e < b) != (r.e < b)) {
            pts.push((f64::NAN, f64::NAN));
        }
        pts.push(f(r).unwrap_or((f64::NAN, f64::NAN)));
    }
    pts
}

/// The four-panel figure of one model.
fn figure(
    kind: ModelKind,
    model: &Rheology,
    set: &ParameterSet,
    records: &[Vec<StateRecord>],
    gds: &[f64],
) -> Figure {
    let breaks = model.void_ratio_discontinuities();
    let name = kind.name();
    let log_x = |p: Panel| p.with_scales(Scale::Log10, Scale::Linear);
    // One legend for the γ̇d lines, in the μ–I panel's empty upper left (μ rises with I in every
    // model, or is constant); panels (a) and (b) label their reference lines in their empty upper
    // right (dilute states at high stress do not exist).
    let mut sig = log_x(Panel::new(format!("(a) {name}: e – σz"), "σz (Pa)", "void ratio e"))
        .with_legend(Legend::UpperRight);
    let mut tau = log_x(Panel::new(format!("(b) {name}: e – τxz"), "τxz (Pa)", "void ratio e"))
        .with_legend(Legend::UpperRight);
    let mut mu = log_x(Panel::new(format!("(c) {name}: μ – I"), "inertial number I", "μ = τxz/σz"))
        .with_legend(Legend::UpperLeft);
    let mut temp =
        log_x(Panel::new(format!("(d) {name}: e – T"), "granular temperature T (m²/s²)", "void ratio e"))
            .with_legend(Legend::Hidden);
    for (i, (recs, &gd)) in records.iter().zip(gds).enumerate() {
        let line = |label: String, pts| Series::line(label, pts).with_color(i);
        sig.push(line(String::new(), line_points(recs, &breaks, |r| r.sigma_z.map(|s| (s, r.e)))));
        tau.push(line(String::new(), line_points(recs, &breaks, |r| r.tau_xz.map(|t| (t, r.e)))));
        mu.push(line(gd_label(gd), line_points(recs, &breaks, |r| r.inertial_number.zip(r.mu))));
        temp.push(line(String::new(), line_points(recs, &breaks, |r| r.temperature.map(|t| (t, r.e)))));
    }
    // Reference lines, drawn only over the ranges the states cover.
    let valid: Vec<&StateRecord> = records.iter().flatten().filter(|r| r.is_valid()).collect();
    let range = |f: &dyn Fn(&StateRecord) -> Option<f64>| {
        let vals = valid.iter().filter_map(|r| f(r));
        vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)))
    };
    let (e_lo, e_hi) = range(&|r| Some(r.e));
    let (s_lo, s_hi) = range(&|r| r.sigma_z);
    let (t_lo, t_hi) = range(&|r| r.tau_xz);
    let (i_lo, i_hi) = range(&|r| r.inertial_number);
    let csl = set.critical_state;
    let black = 7;
    let n = 200;
    if e_lo < e_hi {
        let es: Vec<f64> = (0..=n).map(|k| e_lo + (e_hi - e_lo) * k as f64 / n as f64).collect();
        let within = |x: f64, lo: f64, hi: f64| x >= lo && x <= hi;
        let sigma_f = |e: f64| csl.frictional_normal_stress(e);
        let pts: Vec<(f64, f64)> =
            es.iter().map(|&e| (sigma_f(e), e)).filter(|p| within(p.0, s_lo, s_hi)).collect();
        sig.push(Series::line("CSL (Eq. 6.3a)", pts).with_marker(Marker::Dashed).with_color(black));
        let pts: Vec<(f64, f64)> =
            es.iter().map(|&e| (csl.friction * sigma_f(e), e)).filter(|p| within(p.0, t_lo, t_hi)).collect();
        tau.push(
            Series::line("CSL: τxz = μcs σz^f (Eq. 6.3b)", pts).with_marker(Marker::Dashed).with_color(black),
        );
    }
    if s_lo < s_hi {
        let stresses: Vec<f64> = (0..=n).map(|k| s_lo * (s_hi / s_lo).powf(k as f64 / n as f64)).collect();
        if let Some(cibl) = set.cibl {
            let pts: Vec<(f64, f64)> =
                stresses.iter().filter_map(|&s| cibl.void_ratio(s).ok().map(|e| (s, e))).collect();
            sig.push(Series::line("CIBL (Eq. 5.3)", pts).with_marker(Marker::Dotted).with_color(black));
        }
        if let Rheology::StressCoefficient(m) = model {
            let e_star = m.random_loose_void_ratio;
            sig.push(
                Series::line("e* (horizontal CIBL, Sec. 6.3.2)", vec![(s_lo, e_star), (s_hi, e_star)])
                    .with_marker(Marker::ThinLine)
                    .with_color(black),
            );
        }
    }
    if i_lo < i_hi && !matches!(model, Rheology::MuI(_)) {
        mu.push(
            Series::line("μcs", vec![(i_lo, csl.friction), (i_hi, csl.friction)])
                .with_marker(Marker::Dashed)
                .with_color(black),
        );
    }
    if matches!(model, Rheology::MuI(_)) {
        temp.title = format!("(d) {name}: no granular temperature");
    }
    let mut fig = Figure::new(vec![sig, tau, mu, temp], 2);
    fig.panel_size = (720, 540);
    fig
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn void_ratio_ranges_parse_exactly() {
        let es = parse_void_ratios("0.60:1.30:0.01").expect("range");
        assert_eq!(es.len(), 71);
        assert_eq!((es[0], es[25], es[70]), (0.6, 0.85, 1.3));
        assert_eq!(parse_void_ratios("0.7,0.8").expect("list"), vec![0.7, 0.8]);
        assert_eq!(parse_void_ratios("0.7:0.7:0.1").expect("one"), vec![0.7]);
        for bad in ["0.7:0.6:0.01", "0.6:0.7:0", "0.6:0.7:-1", "a:b:c", "0.6:0.7", "0.6:0.7:1:2", "nan"] {
            assert!(parse_void_ratios(bad).is_err(), "{bad}");
        }
        let msg = parse_void_ratios("0.6:0.7:0").expect_err("zero step").to_string();
        assert!(msg.contains("STEP") && msg.contains("(0, ∞)"), "{msg}");
    }

    #[test]
    fn lines_break_at_discontinuities_and_invalid_states() {
        let rec = |e: f64, s: Option<f64>| {
            let mut r = StateRecord::empty(ModelKind::StressCoefficient, e, 1.0, 0.04);
            r.sigma_z = s;
            r
        };
        let recs = [rec(0.83, Some(3.0)), rec(0.84, Some(2.0)), rec(0.85, Some(1.0)), rec(0.86, None)];
        let pts = line_points(&recs, &[0.85], |r| r.sigma_z.map(|s| (s, r.e)));
        assert_eq!(pts.len(), 5);
        assert!(pts[2].0.is_nan() && pts[4].0.is_nan() && pts[3] == (1.0, 0.85));
    }
}
