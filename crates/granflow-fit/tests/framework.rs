//! The framework fit on synthetic DEM points: drawn from known lines (CSL Eq. 5.1/5.2, CIBL
//! Eq. 5.3, straight supercritical lines) and from a model preset (Savage 1982, thesis Table 6.1)
//! with noise from a fixed-seed generator. The fit must recover the lines within three of its own
//! standard errors, and over many seeds the scatter of the estimates must match the reported
//! errors.

use granflow_fit::framework::{
    FrameworkFit, FrameworkOptions, Part, THESIS_KINETIC, fit_framework, kinetic_normal_stress,
};
use granflow_fit::points::Measured;
use granflow_fit::{DemPoint, FitError};
use granflow_rheology::presets::preset;
use granflow_rheology::{ModelKind, Regime};

const RHO: f64 = 1095.0;
const D: f64 = 0.04;
const GAMMA: f64 = 0.85;
const LAMBDA: f64 = 0.027;
const MU_CS: f64 = 0.34;
const OMEGA: f64 = 0.85;
const KAPPA: f64 = 0.005;

/// SplitMix64 (Steele, Lea & Flood 2014) with Box–Muller normals: a fixed-seed generator.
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

fn measured(value: f64, err: Option<f64>) -> Measured {
    Measured { value, err }
}

/// A point (e, σz, τ, γ̇d) with the given standard errors (`None`: no `_err` column).
fn point(
    name: String,
    e: (f64, Option<f64>),
    s: (f64, Option<f64>),
    t: (f64, Option<f64>),
    gd: f64,
) -> DemPoint {
    DemPoint {
        name,
        void_ratio: measured(e.0, e.1),
        sigma_z: measured(s.0, s.1),
        tau_xz: measured(t.0, t.1),
        shear_velocity: measured(gd, None),
        shear_rate: measured(gd / D, None),
        diameter: D,
        density: RHO,
        granular_temperature: None,
        steady_state_found: true,
        group_value: None,
    }
}

/// Noise levels of the synthetic points: σ of e, relative σ of σz and of τ.
#[derive(Clone, Copy)]
struct Noise {
    e: f64,
    sigma_rel: f64,
    tau_rel: f64,
    /// Write the `_err` columns.
    with_errors: bool,
}

const NOISE: Noise = Noise { e: 0.004, sigma_rel: 0.01, tau_rel: 0.03, with_errors: true };

/// A noisy point drawn at the true state (e, σz, τ).
fn noisy(rng: &mut Rng, name: String, e: f64, s: f64, t: f64, gd: f64, n: Noise) -> DemPoint {
    let err = |v: f64| n.with_errors.then_some(v);
    let s_m = s * (1.0 + n.sigma_rel * rng.normal());
    point(
        name,
        (e + n.e * rng.normal(), err(n.e)),
        (s_m, err(n.sigma_rel * s)),
        (t * (1.0 + n.tau_rel * rng.normal()), err(n.tau_rel * t)),
        gd,
    )
}

/// Quasi-static points on the CSL: 10 stresses from 1 kPa to 1 MPa, γ̇d giving I = 10⁻⁴.
fn csl_points(rng: &mut Rng, n: Noise) -> Vec<DemPoint> {
    (0..10)
        .map(|k| {
            let s = 10f64.powf(3.0 + k as f64 / 3.0);
            let gd = 1e-4 * (s / RHO).sqrt();
            noisy(rng, format!("cs{k}"), GAMMA - LAMBDA * s.log10(), s, MU_CS * s, gd, n)
        })
        .collect()
}

fn fit(points: &[DemPoint]) -> FrameworkFit {
    fit_framework(points, &FrameworkOptions::default()).expect("framework fit")
}

fn within(name: &str, est: f64, err: f64, truth: f64, k: f64) {
    assert!(err.is_finite() && err > 0.0, "{name}: error {err}");
    assert!((est - truth).abs() <= k * err, "{name} = {est} ± {err}, true {truth}");
}

#[test]
fn csl_and_supercritical_lines_are_recovered_within_three_standard_errors() {
    let mut rng = Rng(7);
    let mut pts = csl_points(&mut rng, NOISE);
    // Two supercritical lines (γ̇d = 1 and 2 m/s, with small spreads in γ̇d inside the group):
    // e = a + b log10 σz over 1–100 kPa.
    let lines = [(1.0, 1.10, -0.04), (2.0, 1.30, -0.07)];
    for (g, &(gd, a, b)) in lines.iter().enumerate() {
        for k in 0..8 {
            let s = 10f64.powf(3.0 + 2.0 * k as f64 / 7.0);
            let gd_k = gd * (1.0 + 0.01 * (k % 3) as f64);
            pts.push(noisy(&mut rng, format!("sc{g}-{k}"), a + b * s.log10(), s, 0.5 * s, gd_k, NOISE));
        }
    }
    let f = fit(&pts);
    assert_eq!(f.counts.quasi_static, 10, "{:?}", f.counts);
    assert!(f.points[..10].iter().all(|p| p.regime == Regime::QuasiStatic));
    let csl = f.csl.require("CSL").expect("CSL");
    within("Γ", csl.gamma, csl.gamma_err, GAMMA, 3.0);
    within("λ", csl.lambda, csl.lambda_err, LAMBDA, 3.0);
    within("μcs", csl.mu_cs, csl.mu_cs_err, MU_CS, 3.0);
    // The quasi-static points are one group (I = 10⁻⁴ gives γ̇d rising with σz, so several);
    // the two supercritical groups are found whatever the CSL groups are.
    for &(gd, a, b) in &lines {
        let g = f.groups.iter().find(|g| (g.shear_velocity - gd).abs() < 0.05 * gd).expect("group");
        assert_eq!(g.points.len(), 8);
        let line = g.line.require("supercritical line").expect("line");
        within("a", line.intercept, line.intercept_err, a, 3.0);
        within("b", line.slope, line.slope_err, b, 3.0);
    }
    assert_eq!(f.counts.supercritical_lines, 2);
}

/// Spread of the estimates over seeds against the mean reported error: (ratio for each
/// parameter).
fn spread_ratio(samples: &[(f64, f64)]) -> f64 {
    let n = samples.len() as f64;
    let mean = samples.iter().map(|s| s.0).sum::<f64>() / n;
    let sd = (samples.iter().map(|s| (s.0 - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let err = samples.iter().map(|s| s.1).sum::<f64>() / n;
    sd / err
}

#[test]
fn csl_errors_match_the_scatter_over_many_seeds() {
    for noise in [NOISE, Noise { with_errors: false, ..NOISE }] {
        let (mut g, mut l, mut m) = (Vec::new(), Vec::new(), Vec::new());
        for seed in 0..300 {
            let mut rng = Rng(1000 + seed);
            let f = fit(&csl_points(&mut rng, noise));
            let c = f.csl.require("CSL").expect("CSL");
            g.push((c.gamma, c.gamma_err));
            l.push((c.lambda, c.lambda_err));
            m.push((c.mu_cs, c.mu_cs_err));
        }
        for (name, s) in [("Γ", &g), ("λ", &l), ("μcs", &m)] {
            let r = spread_ratio(s);
            // 300 seeds: the sample spread is known to ~4 %; WLS errors are inflated by
            // max(1, χ²/ν) (≈ +10 % on average for ν = 8), OLS errors are unbiased in the mean.
            assert!(
                (0.75..1.25).contains(&r),
                "{name} (errors given: {}): spread/error = {r}",
                noise.with_errors
            );
        }
    }
}

/// γ̇d groups whose points follow kinetic theory above the CIBL (Ω, κ) and depart from it (σz
/// three times the kinetic value) below: the boundary of each group is where the kinetic-theory
/// line crosses the CIBL. The e grid of each group has a random offset, so the boundary falls
/// anywhere inside a bracket.
fn cibl_points(rng: &mut Rng) -> Vec<DemPoint> {
    let kt = THESIS_KINETIC;
    let mut pts = Vec::new();
    for (g, &gd) in [0.3, 1.0, 3.0, 10.0, 30.0].iter().enumerate() {
        let boundary = |e: f64| e - OMEGA - KAPPA * kinetic_normal_stress(&kt, e, gd, RHO).log10();
        let (mut lo, mut hi) = (0.66, 1.5);
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if boundary(mid) > 0.0 { hi = mid } else { lo = mid }
        }
        let e_b = 0.5 * (lo + hi);
        let step = 0.02;
        let offset = step * rng.uniform();
        for k in 0..16 {
            let e = e_b + 0.15 - offset - step * k as f64;
            let s_kt = kinetic_normal_stress(&kt, e, gd, RHO);
            let s = if e >= e_b { s_kt } else { 3.0 * s_kt };
            let n = Noise { e: 0.001, sigma_rel: 0.02, tau_rel: 0.02, with_errors: true };
            pts.push(noisy(rng, format!("g{g}-{k}"), e, s, 0.4 * s, gd, n));
        }
    }
    pts
}

#[test]
fn cibl_is_recovered_from_where_kinetic_theory_departs() {
    let mut rng = Rng(42);
    let f = fit(&cibl_points(&mut rng));
    assert_eq!(f.counts.boundary_points, 5, "{:?}", f.boundary_points);
    assert_eq!(f.counts.quasi_static, 0);
    assert!(f.counts.collisional > 0 && f.counts.intermediate > 0);
    let c = f.cibl.require("CIBL").expect("CIBL");
    within("Ω", c.omega, c.omega_err, OMEGA, 3.0);
    within("κ", c.kappa, c.kappa_err, KAPPA, 3.0);
    // Every boundary point lies between a collisional point and the first departing one.
    for b in &f.boundary_points {
        assert_eq!(f.points[b.upper].regime, Regime::Collisional);
        assert_eq!(f.points[b.lower].regime, Regime::Intermediate);
        assert!((0.0..=1.0).contains(&b.fraction));
    }
    // No quasi-static points: the CSL is reported missing, with the reason.
    let e = f.csl.require("critical state line").expect_err("no CSL").to_string();
    assert!(e.contains("critical state line") && e.contains("quasi-static"), "{e}");
}

#[test]
fn cibl_errors_match_the_scatter_over_many_seeds() {
    let (mut o, mut k) = (Vec::new(), Vec::new());
    for seed in 0..200 {
        let mut rng = Rng(5000 + seed);
        let f = fit(&cibl_points(&mut rng));
        let c = f.cibl.require("CIBL").expect("CIBL");
        o.push((c.omega, c.omega_err));
        k.push((c.kappa, c.kappa_err));
    }
    for (name, s) in [("Ω", &o), ("κ", &k)] {
        let r = spread_ratio(s);
        // Bracket errors (|Δ|/√12) are exact for a uniform offset; χ²/ν of 5 points scales them up
        // by max(1, χ²/3): the ratio sits somewhat below 1.
        assert!((0.5..1.3).contains(&r), "{name}: spread/error = {r}");
    }
}

#[test]
fn savage_1982_preset_gives_its_csl_and_a_cibl_where_friction_adds_a_fifth() {
    // Points of the Savage (1982) model with the Table 6.1 parameters (Rheology enum), 1 % noise:
    // slow shear (γ̇d = 10⁻⁴ m/s) gives the CSL; faster groups give supercritical lines whose
    // kinetic-theory share falls with e. Its kinetic theory is the one of the departure test, so a
    // point departs where the frictional stress exceeds 20 % of the kinetic stress.
    let set = preset("table-6.1").expect("preset");
    let model = set.build(ModelKind::Savage1982).expect("model");
    let mut rng = Rng(3);
    let n = Noise { e: 0.002, sigma_rel: 0.01, tau_rel: 0.01, with_errors: true };
    let mut pts = Vec::new();
    for k in 0..8 {
        let e = 0.70 + 0.0125 * k as f64;
        let st = model.state(e, 1e-4, RHO).expect("state");
        pts.push(noisy(&mut rng, format!("qs{k}"), e, st.sigma_z, st.tau_xz, 1e-4, n));
    }
    let gds = [0.5, 1.0, 2.0, 4.0];
    for (g, &gd) in gds.iter().enumerate() {
        for k in 0..25 {
            let e = 0.70 + 0.02 * k as f64;
            let st = model.state(e, gd, RHO).expect("state");
            pts.push(noisy(&mut rng, format!("g{g}-{k}"), e, st.sigma_z, st.tau_xz, gd, n));
        }
    }
    let f = fit(&pts);
    assert_eq!(f.counts.quasi_static, 8, "{:?}", f.counts);
    let csl = f.csl.require("CSL").expect("CSL");
    within("Γ", csl.gamma, csl.gamma_err, set.critical_state.gamma, 3.0);
    within("λ", csl.lambda, csl.lambda_err, set.critical_state.lambda, 3.0);
    within("μcs", csl.mu_cs, csl.mu_cs_err, set.critical_state.friction, 3.0);
    assert_eq!(f.counts.boundary_points, gds.len());
    // At each boundary point the model itself has σz/σz^KT ≈ 1.2 (the tolerance), up to the
    // linear interpolation over a 0.02 bracket and the noise.
    for b in &f.boundary_points {
        let gd = f.groups[b.group].shear_velocity;
        let ratio = model.state(b.void_ratio, gd, RHO).expect("state").sigma_z
            / kinetic_normal_stress(&THESIS_KINETIC, b.void_ratio, gd, RHO);
        assert!((ratio - 1.2).abs() < 0.1, "γ̇d = {gd}: σz/σz^KT = {ratio} at e = {}", b.void_ratio);
    }
    let c = f.cibl.require("CIBL").expect("CIBL");
    assert!(c.omega_err > 0.0 && c.kappa_err > 0.0 && c.omega.is_finite() && c.kappa.is_finite());
    // Collisional points lie above the fitted CIBL (within 3 errors of the line's residual).
    for p in f.points.iter().zip(&pts).filter(|(c, _)| c.regime == Regime::Collisional) {
        let e_line = c.omega + c.kappa * p.1.sigma_z.value.log10();
        assert!(p.1.void_ratio.value > e_line - 0.05, "{} below the CIBL", p.0.name);
    }
}

#[test]
fn bad_inputs_give_named_errors() {
    let o = FrameworkOptions::default();
    let e = fit_framework(&[], &o).expect_err("empty");
    assert!(matches!(e, FitError::NotEnoughPoints { .. }) && e.to_string().contains("no points"), "{e}");
    let mut rng = Rng(1);
    let mut pts = csl_points(&mut rng, NOISE);
    pts[3].sigma_z.value = -1.0;
    let e = fit_framework(&pts, &o).expect_err("negative σz").to_string();
    assert!(e.contains("cs3") && e.contains("sigma_z"), "{e}");
    pts[3].sigma_z.value = f64::NAN;
    assert!(fit_framework(&pts, &o).expect_err("NaN").to_string().contains("sigma_z"));
    let bad = FrameworkOptions { kinetic_tolerance: 0.0, ..o };
    assert!(fit_framework(&pts, &bad).expect_err("tol").to_string().contains("kinetic_tolerance"));
    let bad = FrameworkOptions { quasi_static_inertial_number: -1.0, ..o };
    assert!(fit_framework(&pts, &bad).expect_err("I").to_string().contains("quasi_static_inertial_number"));

    // Two quasi-static points without errors: the CSL needs three.
    let mut rng = Rng(2);
    let two: Vec<DemPoint> =
        csl_points(&mut rng, Noise { with_errors: false, ..NOISE }).into_iter().take(2).collect();
    let f = fit_framework(&two, &o).expect("fit");
    let Part::NotFitted(why) = &f.csl else { panic!("CSL fitted from 2 points") };
    assert!(why.contains("2 point(s), at least 3"), "{why}");
    // Quasi-static points at one stress: no slope.
    let mut rng = Rng(3);
    let one_stress: Vec<DemPoint> = (0..5)
        .map(|k| noisy(&mut rng, format!("p{k}"), 0.75, 1e5 * (1.0 + 0.001 * k as f64), 3.4e4, 1e-5, NOISE))
        .collect();
    let f = fit_framework(&one_stress, &o).expect("fit");
    let e = f.csl.require("critical state line").expect_err("one stress").to_string();
    assert!(e.contains("critical state line") && e.contains("σz spans"), "{e}");
    // Quasi-static points whose e rises with σz: the line is reported (a measurement) but
    // flagged as no model CSL.
    let rising: Vec<DemPoint> = (0..4)
        .map(|k| {
            let s = 10f64.powf(3.0 + k as f64);
            point(format!("r{k}"), (0.7 + 0.01 * k as f64, None), (s, None), (0.3 * s, None), 1e-6)
        })
        .collect();
    let f = fit_framework(&rising, &o).expect("fit");
    let Part::Fitted(csl) = &f.csl else { panic!("rising CSL not reported") };
    assert!(!csl.lambda_positive && (csl.lambda + 0.01).abs() < 1e-9, "{}", csl.lambda);
    // Nothing crosses from kinetic theory to departure: the CIBL is missing, and says so.
    assert!(f.cibl.require("CIBL").expect_err("no CIBL").to_string().contains("kinetic theory"));
    assert!(f.not_fitted().iter().any(|(what, _)| what.contains("boundary")));
}
