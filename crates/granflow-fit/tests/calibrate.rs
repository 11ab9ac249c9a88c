//! The calibration of constitutive-model parameters on synthetic DEM points: points generated
//! from a preset model at chosen (e, γ̇d) with fixed-seed noise of known size.

use granflow_fit::calibrate::{
    Calibration, FitOptions, Formulation, Objective, ParameterChoice, calibrate, error_summary,
    log_stress_sensitivities,
};
use granflow_fit::points::Measured;
use granflow_fit::{DemPoint, FitError};
use granflow_rheology::presets::preset;
use granflow_rheology::{ModelKind, ParameterSet, Rheology};

const DENSITY: f64 = 1095.0;
const DIAMETER: f64 = 0.04;

/// Fixed-seed standard normals (SplitMix64 and Box–Muller), independent of the crate's own.
struct Normals(u64);
impl Normals {
    fn next(&mut self) -> f64 {
        let mut u = || {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            (((z ^ (z >> 31)) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        let (a, b) = (u(), u());
        (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
    }
}

fn measured(value: f64, err: Option<f64>) -> Measured {
    Measured { value, err }
}

/// Points of `model` at every (e, γ̇d) where it has a state, with σz and τxz multiplied by
/// exp(noise·N(0,1)) and `noise` as their relative standard error (`None`: exact values and no
/// standard errors).
fn synthetic(model: &Rheology, states: &[(f64, f64)], noise: Option<f64>, seed: u64) -> Vec<DemPoint> {
    let mut n = Normals(seed);
    let mut points = Vec::new();
    for (i, &(e, gd)) in states.iter().enumerate() {
        let Ok(s) = model.state(e, gd, DENSITY) else { continue };
        let (fs, ft) = match noise {
            Some(sd) => ((sd * n.next()).exp(), (sd * n.next()).exp()),
            None => (1.0, 1.0),
        };
        let (sz, tx) = (s.sigma_z * fs, s.tau_xz * ft);
        points.push(DemPoint {
            name: format!("s{i}"),
            void_ratio: measured(e, None),
            sigma_z: measured(sz, noise.map(|r| r * sz)),
            tau_xz: measured(tx, noise.map(|r| r * tx)),
            shear_velocity: measured(gd, None),
            shear_rate: measured(gd / DIAMETER, None),
            diameter: DIAMETER,
            density: DENSITY,
            granular_temperature: None,
            steady_state_found: true,
            group_value: None,
        });
    }
    points
}

fn grid(voids: &[f64], velocities: &[f64]) -> Vec<(f64, f64)> {
    voids.iter().flat_map(|&e| velocities.iter().map(move |&v| (e, v))).collect()
}

fn set(name: &str) -> ParameterSet {
    preset(name).expect("preset")
}

/// Every free parameter within `k` standard errors of its true value (from `truth`).
fn assert_recovered(fit: &Calibration, truth: &ParameterSet, k: f64) {
    for p in fit.parameters.iter().filter(|p| p.free) {
        let true_value = granflow_fit::calibrate::parameters::get(truth, &p.key).expect("true value");
        let se = p.standard_error.unwrap_or_else(|| panic!("{}: no standard error; {:?}", p.key, fit.notes));
        assert!(
            (p.value - true_value).abs() <= k * se,
            "{}: fitted {} ± {se}, true {true_value} ({:.2} standard errors)",
            p.key,
            p.value,
            (p.value - true_value).abs() / se
        );
    }
}

fn print_fit(fit: &Calibration) {
    for p in &fit.parameters {
        eprintln!(
            "{:32} {:>12.6e} ± {:>10.3e}  start {:>10.4e} free {}",
            p.key,
            p.value,
            p.standard_error.unwrap_or(f64::NAN),
            p.start,
            p.free
        );
    }
    eprintln!("s² = {:.3}  fit {:?}  notes {:?}", fit.residual_variance, fit.fit, fit.notes);
    for s in &fit.starts {
        eprintln!("  start {:12} cost {:?} it {} {} {:?}", s.name, s.cost, s.iterations, s.reason, s.values);
    }
}

#[test]
fn savage_1982_parameters_are_recovered_within_three_standard_errors() {
    let truth = set("table-6.1");
    let model = truth.build(ModelKind::Savage1982).expect("model");
    let states = grid(&[0.68, 0.72, 0.76, 0.80, 0.85, 0.90, 0.95], &[0.1, 0.3, 1.0, 3.0]);
    let points = synthetic(&model, &states, Some(0.03), 7);
    assert!(points.len() >= 20, "{}", points.len());
    // Start away from the truth: Table 6.3's CSL with other kinetic parameters.
    let mut start = truth.clone();
    start.max_solid_fraction = 0.63;
    start.restitution = Some(0.7);
    start.critical_state.gamma = 0.9;
    start.critical_state.lambda = 0.03;
    start.critical_state.friction = 0.4;
    let options = FitOptions { random_starts: 1, preset_starts: false, ..FitOptions::default() };
    let choice = ParameterChoice::new(ModelKind::Savage1982, &start, &options).expect("choice");
    let fit = calibrate(&points, &choice, Some(("table-6.1", &truth)), &options).expect("fit");
    print_fit(&fit);
    assert_eq!(fit.free_parameters, 5);
    assert_recovered(&fit, &truth, 3.0);
    // The truth's own error is at the noise level (3 %), and the fit does no worse.
    let reference = fit.reference.as_ref().expect("reference");
    for rms in [reference.rms_relative_error_sigma_z, reference.rms_relative_error_tau_xz] {
        assert!(rms > 0.015 && rms < 0.045, "reference rms {rms}");
    }
    assert!(fit.fit.rms_relative_error_sigma_z <= reference.rms_relative_error_sigma_z * 1.05);
    assert!(fit.residual_variance > 0.4 && fit.residual_variance < 2.0, "{}", fit.residual_variance);
    // Correlations are a symmetric matrix with unit diagonal.
    for a in 0..5 {
        assert!((fit.correlation[a][a].expect("corr") - 1.0).abs() < 1e-9);
        for b in 0..5 {
            let (x, y) = (fit.correlation[a][b].expect("corr"), fit.correlation[b][a].expect("corr"));
            assert!((x - y).abs() < 1e-9 && x.abs() <= 1.0 + 1e-9);
        }
    }
}

#[test]
fn stress_coefficient_parameters_are_recovered_within_three_standard_errors() {
    let truth = set("table-6.3");
    let model = truth.build(ModelKind::StressCoefficient).expect("model");
    // Intermediate states below e* = 0.85 and collisional ones above, none within 0.02 of e*
    // (where the model is discontinuous, Eq. 6.15).
    let states = grid(&[0.70, 0.74, 0.78, 0.81, 0.83, 0.87, 0.92, 1.0], &[0.1, 0.25, 0.6, 1.5]);
    let points = synthetic(&model, &states, Some(0.03), 11);
    assert!(points.len() >= 20, "{}", points.len());
    // Start from Table 6.4's β1 and kinetic parameters (the inclined-flow set).
    let mut start = truth.clone();
    start.max_solid_fraction = 0.63;
    start.restitution = Some(0.7);
    start.random_loose_void_ratio = Some(0.86);
    start.beta1 = Some(granflow_rheology::Beta1Params { m1: 0.01, m2: 150.0, m3: 0.7, m4: 1.0, m5: 0.035 });
    let options = FitOptions { random_starts: 0, preset_starts: false, ..FitOptions::default() };
    let choice = ParameterChoice::new(ModelKind::StressCoefficient, &start, &options).expect("choice");
    let fit = calibrate(&points, &choice, Some(("table-6.3", &truth)), &options).expect("fit");
    print_fit(&fit);
    assert_eq!(
        fit.correlation_keys,
        ["max_solid_fraction", "restitution", "random_loose_void_ratio", "beta1.m2", "beta1.m3", "beta1.m5"]
    );
    assert_recovered(&fit, &truth, 3.0);
    let reference = fit.reference.as_ref().expect("reference");
    assert!(reference.rms_relative_error_sigma_z < 0.045 && reference.rms_relative_error_sigma_z > 0.015);
    assert!(fit.fit.rms_relative_error_tau_xz <= reference.rms_relative_error_tau_xz * 1.05);
}

#[test]
fn exact_points_are_fitted_exactly_from_a_distant_start() {
    // μ(I): a smooth model with a closed form; without noise the fit must land on the truth.
    let truth = set("jop-2006");
    let model = truth.build(ModelKind::MuI).expect("model");
    let states = grid(&[0.68, 0.72, 0.78, 0.85, 0.95], &[0.05, 0.2, 1.0]);
    let points = synthetic(&model, &states, None, 1);
    let mut start = truth.clone();
    let m = start.mu_i.as_mut().expect("mu_i");
    m.static_friction = 0.3;
    m.limit_friction = 0.8;
    m.reference_inertial_number = 0.5;
    m.max_solid_fraction = 0.62;
    m.min_solid_fraction = 0.35;
    let options = FitOptions { random_starts: 6, preset_starts: false, ..FitOptions::default() };
    let choice = ParameterChoice::new(ModelKind::MuI, &start, &options).expect("choice");
    let fit = calibrate(&points, &choice, None, &options).expect("fit");
    print_fit(&fit);
    for p in &fit.parameters {
        let t = granflow_fit::calibrate::parameters::get(&truth, &p.key).expect("truth");
        assert!((p.value - t).abs() < 1e-6 * t.abs().max(1e-3), "{}: {} vs {t}", p.key, p.value);
    }
    assert!(fit.fit.rms_relative_error_sigma_z < 1e-8 && fit.fit.rms_relative_error_tau_xz < 1e-8);
}

#[test]
fn parameter_jacobian_agrees_with_closed_forms() {
    // Savage 1982: σz = 10^((Γ−e)/λ) + ρ g1 T, τxz = μcs 10^((Γ−e)/λ) + ρ g2 γ̇d √T (Eq. 6.1–6.3),
    // with T independent of Γ, λ, μcs; so with r = (ln σz/σ, ln τ/τ)/f (no errors, floor f):
    // ∂r_σ/∂Γ = (ln 10/λ) σf/σz / f, ∂r_σ/∂λ = −(ln 10)(Γ−e)/λ² σf/σz / f, ∂r_σ/∂μcs = 0,
    // ∂r_τ/∂μcs = σf/τ / f.
    let truth = set("table-6.1");
    let model = truth.build(ModelKind::Savage1982).expect("model");
    let points = synthetic(&model, &grid(&[0.7, 0.8, 0.9], &[0.3, 1.0]), None, 3);
    let options = FitOptions {
        fixed: vec![("max_solid_fraction".into(), None), ("restitution".into(), None)],
        ..FitOptions::default()
    };
    let choice = ParameterChoice::new(ModelKind::Savage1982, &truth, &options).expect("choice");
    let keys: Vec<&str> = choice.free.iter().map(|f| f.key.as_str()).collect();
    assert_eq!(keys, ["critical_state.gamma", "critical_state.lambda", "critical_state.friction"]);
    let floor = options.relative_error_floor;
    let objective =
        Objective::new(&points, &choice, &model, floor, Formulation::Stresses).expect("objective");
    let theta = choice.values(&truth);
    let j = objective.jacobian(&theta).expect("jacobian");
    let csl = truth.critical_state;
    for (i, p) in points.iter().enumerate() {
        let s = model.state(p.void_ratio.value, p.shear_velocity.value, DENSITY).expect("state");
        let sf = s.frictional_normal_stress.expect("σf");
        let ln10 = std::f64::consts::LN_10;
        let expected = [
            [
                ln10 / csl.lambda * sf / s.sigma_z,
                -ln10 * (csl.gamma - p.void_ratio.value) / csl.lambda.powi(2) * sf / s.sigma_z,
                0.0,
            ],
            [
                ln10 / csl.lambda * csl.friction * sf / s.tau_xz,
                -ln10 * (csl.gamma - p.void_ratio.value) / csl.lambda.powi(2) * csl.friction * sf / s.tau_xz,
                sf / s.tau_xz,
            ],
        ];
        for (row, exp) in expected.iter().enumerate() {
            for (k, &x) in exp.iter().enumerate() {
                let got = j.get(2 * i + row, k) * floor;
                assert!(
                    (got - x).abs() <= 1e-6 * x.abs().max(1e-3),
                    "point {i} row {row} col {k}: {got} vs {x}"
                );
            }
        }
    }
}

#[test]
fn state_sensitivities_agree_with_finite_differences() {
    // The exact (num-dual) ∂ln σz/∂e, ∂ln τxz/∂(γ̇d), … of the effective variance, against
    // central differences of the f64 model, for every model and an intermediate state.
    for (name, kind) in [
        ("table-6.3", ModelKind::StressCoefficient),
        ("table-6.1", ModelKind::Savage1982),
        ("table-6.1", ModelKind::Louge2003),
        ("table-6.2", ModelKind::Savage1998),
        ("jop-2006", ModelKind::MuI),
    ] {
        let model = set(name).build(kind).expect("model");
        let (e, gd) = (0.78, 0.4);
        let g = log_stress_sensitivities(&model, e, gd, DENSITY).expect("sensitivities");
        let ln = |e: f64, gd: f64| {
            let s = model.state(e, gd, DENSITY).expect("state");
            [s.sigma_z.ln(), s.tau_xz.ln()]
        };
        for (dim, step) in [(0usize, 1e-6), (1, 1e-6)] {
            let (a, b) = if dim == 0 {
                (ln(e + step, gd), ln(e - step, gd))
            } else {
                (ln(e, gd + step), ln(e, gd - step))
            };
            for k in 0..2 {
                let fd = (a[k] - b[k]) / (2.0 * step);
                assert!(
                    (fd - g[dim][k]).abs() <= 1e-5 * fd.abs().max(1.0),
                    "{kind} d{dim} {k}: {fd} vs {}",
                    g[dim][k]
                );
            }
        }
    }
}

#[test]
fn void_ratio_errors_weight_the_points_by_their_effective_variance() {
    // A point with e_err gets s_σ² = floor² + (∂lnσ/∂e)² e_err²: quasi-static points, where the CSL
    // makes ∂lnσz/∂e ≈ −ln10/λ ≈ −85, are down-weighted by the void-ratio error.
    let truth = set("table-6.1");
    let model = truth.build(ModelKind::Savage1982).expect("model");
    let mut points = synthetic(&model, &[(0.7, 0.05), (0.95, 3.0)], None, 5);
    for p in &mut points {
        p.void_ratio.err = Some(0.005);
    }
    let choice = ParameterChoice::new(ModelKind::Savage1982, &truth, &FitOptions::default()).expect("choice");
    let objective = Objective::new(&points, &choice, &model, 0.01, Formulation::Stresses).expect("objective");
    for (p, l) in points.iter().zip(&objective.factors) {
        let g =
            log_stress_sensitivities(&model, p.void_ratio.value, p.shear_velocity.value, DENSITY).expect("g");
        let expected = (0.01f64.powi(2) + (g[0][0] * 0.005).powi(2)).sqrt();
        assert!((l[0] - expected).abs() < 1e-12 * expected, "{} vs {expected}", l[0]);
    }
    assert!(objective.factors[0][0] > 5.0 * objective.factors[1][0], "{:?}", objective.factors);
}

#[test]
fn bad_inputs_give_named_errors() {
    let truth = set("table-6.3");
    let model = truth.build(ModelKind::StressCoefficient).expect("model");
    let points = synthetic(&model, &grid(&[0.75, 0.9], &[0.3, 1.0]), Some(0.02), 2);
    let opts = FitOptions::default();
    let choice = ParameterChoice::new(ModelKind::StressCoefficient, &truth, &opts).expect("choice");
    // 2 points = 4 residuals for 6 free parameters.
    match calibrate(&points[..2], &choice, None, &opts) {
        Err(FitError::NotEnoughPoints { reason, .. }) => assert!(reason.contains("6 free"), "{reason}"),
        other => panic!("expected NotEnoughPoints, got {other:?}"),
    }
    let unknown = FitOptions { freed: vec!["beta1.m9".into()], ..FitOptions::default() };
    match ParameterChoice::new(ModelKind::StressCoefficient, &truth, &unknown) {
        Err(FitError::Parameter { key, reason }) => {
            assert_eq!(key, "beta1.m9");
            assert!(reason.contains("beta1.m2") && reason.contains("stress-coefficient"), "{reason}");
        }
        other => panic!("expected Parameter, got {other:?}"),
    }
    // A parameter of another model (A·D of Savage 1998) is not one of the stress-coefficient model.
    let foreign = FitOptions { fixed: vec![("ad_product".into(), Some(0.2))], ..FitOptions::default() };
    assert!(matches!(
        ParameterChoice::new(ModelKind::StressCoefficient, &truth, &foreign),
        Err(FitError::Parameter { .. })
    ));
    let both = FitOptions {
        fixed: vec![("beta1.m1".into(), None)],
        freed: vec!["beta1.m1".into()],
        ..FitOptions::default()
    };
    match ParameterChoice::new(ModelKind::StressCoefficient, &truth, &both) {
        Err(FitError::Parameter { reason, .. }) => assert!(reason.contains("both"), "{reason}"),
        other => panic!("expected Parameter, got {other:?}"),
    }
    for (lo, hi, words) in [
        (0.9, 0.5, "below the upper"),
        (0.0, 0.9, "outside"),
        (f64::NAN, 0.9, "finite"),
        (0.5, 1.2, "outside"),
    ] {
        let b = FitOptions { bounds: vec![("restitution".into(), lo, hi)], ..FitOptions::default() };
        match ParameterChoice::new(ModelKind::StressCoefficient, &truth, &b) {
            Err(FitError::Bounds { key, reason, .. }) => {
                assert_eq!(key, "restitution");
                assert!(reason.contains(words), "{lo} {hi}: {reason}");
            }
            other => panic!("expected Bounds for [{lo}, {hi}], got {other:?}"),
        }
    }
    let fixed_bound = FitOptions { bounds: vec![("beta1.m1".into(), 0.001, 0.1)], ..FitOptions::default() };
    assert!(matches!(
        ParameterChoice::new(ModelKind::StressCoefficient, &truth, &fixed_bound),
        Err(FitError::Bounds { reason, .. }) if reason.contains("not free")
    ));
    // A fixed value outside the model's range fails when the model is built.
    let bad_value = FitOptions { fixed: vec![("restitution".into(), Some(1.5))], ..FitOptions::default() };
    let e = ParameterChoice::new(ModelKind::StressCoefficient, &truth, &bad_value).expect_err("range");
    assert!(e.to_string().contains("restitution"), "{e}");
    // τxz ≤ 0 cannot enter a log residual.
    let mut negative = synthetic(&model, &grid(&[0.75, 0.8, 0.9, 0.95], &[0.3, 1.0]), None, 2);
    negative[1].tau_xz.value = -1.0;
    match calibrate(&negative, &choice, None, &opts) {
        Err(FitError::OutOfRange { field, .. }) => assert!(field.contains("tau_xz"), "{field}"),
        other => panic!("expected OutOfRange, got {other:?}"),
    }
}

#[test]
fn the_reference_error_is_zero_on_its_own_exact_points() {
    let truth = set("table-6.3");
    let model = truth.build(ModelKind::StressCoefficient).expect("model");
    let points = synthetic(&model, &grid(&[0.75, 0.8, 0.9], &[0.3, 1.0]), None, 2);
    let s = error_summary(&model, &points, 0.01);
    assert_eq!(s.evaluated_points, points.len());
    assert!(s.rms_relative_error_sigma_z < 1e-14 && s.chi_square < 1e-20, "{s:?}");
    // Another set is not.
    let other = set("table-6.4").build(ModelKind::StressCoefficient).expect("model");
    let s = error_summary(&other, &points, 0.01);
    assert!(s.rms_relative_error_sigma_z > 0.05, "{s:?}");
}

#[test]
fn errors_in_the_void_ratio_are_propagated_and_the_fit_still_recovers_the_truth() {
    // Savage (1982) points whose measured e carries an error of 0.003 (the states are computed at
    // the true e, the table reports a perturbed one): the effective variance (Orear 1982) takes
    // the e error through ∂ln σz/∂e and ∂ln τxz/∂e, and the recomputed weights settle.
    let truth = set("table-6.1");
    let model = truth.build(ModelKind::Savage1982).expect("model");
    let states = grid(&[0.68, 0.72, 0.76, 0.80, 0.85, 0.90, 0.95], &[0.1, 0.3, 1.0, 3.0]);
    let mut points = synthetic(&model, &states, Some(0.02), 19);
    let mut n = Normals(99);
    for p in &mut points {
        p.void_ratio = measured(p.void_ratio.value + 0.003 * n.next(), Some(0.003));
    }
    let options = FitOptions { random_starts: 0, preset_starts: false, ..FitOptions::default() };
    let choice = ParameterChoice::new(ModelKind::Savage1982, &truth, &options).expect("choice");
    let fit = calibrate(&points, &choice, Some(("table-6.1", &truth)), &options).expect("fit");
    print_fit(&fit);
    assert!(fit.reweightings >= 1, "{}", fit.reweightings);
    assert!(!fit.notes.iter().any(|n| n.contains("effective variances changed")), "{:?}", fit.notes);
    assert_recovered(&fit, &truth, 3.0);
    // Quasi-static points carry the e error (∂ln σz/∂e ≈ −ln 10/λ): their log sd is far above 2 %.
    let quasi_static =
        fit.point_residuals.iter().find(|r| r.shear_velocity == 0.1 && r.void_ratio < 0.7).expect("point");
    assert!(quasi_static.sigma_z_log_sd > 0.1, "{}", quasi_static.sigma_z_log_sd);
    assert!(fit.residual_variance > 0.4 && fit.residual_variance < 2.0, "{}", fit.residual_variance);
}
