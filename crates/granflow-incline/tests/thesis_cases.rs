//! The three inclined-flow cases of the thesis (Tables 6.4–6.6, Figs. 6.8–6.10) solved from the
//! automatic initial guess, and checked against the equations they must satisfy, recomputed in SI
//! units from the profile (granflow-rheology's own coefficients, Eq. 6.9, 6.2h, 6.20, 6.21):
//! momentum balances (Eq. 6.19a–b with the surface load of Eq. 6.21), the base conditions (Eq.
//! 6.20a–b), q_s = 0 at the surface (Eq. 6.21c) and the interior energy balance (Eq. 6.19c).
//! The thesis prints no numeric profiles (its figures are lost), so the profiles are compared only
//! with the behaviour its text describes (Sec. 2.2.5, 6.4.2.3): rough base ⇒ low slip, dense and
//! cool at the base; flat base ⇒ large slip, hot and loose at the base.
//!
//! Tolerances: the residual rows are App. B's scaled equations, converged to max|E| < 1e-10; each
//! bound below is that tolerance carried through the row's scaling into SI units (times 2 for the
//! round-off of recomputing the terms in another order).

mod common;

use common::{solved, thesis_case};
use granflow_incline::{FlowModel, InclineProblem, Outcome, Profile, SolverOptions, solve};
use num_dual::Dual64;

const TOL: f64 = 1e-10;

fn profile(table: &str) -> (InclineProblem, Profile) {
    let p = thesis_case(table);
    let r = solved(&p);
    assert!(r.report.residual_max < TOL, "{}", r.report.residual_max);
    (p, r.profile().unwrap())
}

#[test]
fn momentum_balance_at_every_node() {
    for table in ["6.4", "6.5", "6.6"] {
        let (p, prof) = profile(table);
        let scale = p.stress_scale();
        let h = p.geometry.depth_ratio;
        let tan_t = p.geometry.inclination.tan();
        for (i, q) in prof.points.iter().enumerate() {
            // z-momentum rows are (σ̂z − Ω)/h: |σz − overburden| ≤ h · tol · ρ g d cos θ.
            let dz = (q.sigma_z - q.overburden).abs();
            assert!(dz <= 2.0 * h * TOL * scale, "{table} node {i}: σz − overburden = {dz:.3e} Pa");
            if i > 0 {
                // x-momentum rows are τ̂ − tan θ Ω (unscaled): |τxz − tan θ · overburden| ≤ tol · scale.
                let dx = (q.tau_xz - tan_t * q.overburden).abs();
                assert!(dx <= 2.0 * TOL * scale, "{table} node {i}: τxz − tan θ overburden = {dx:.3e} Pa");
            }
        }
    }
}

#[test]
fn base_x_momentum_balance_converges_at_second_order() {
    // At the base the x-momentum row is the wall condition (Eq. 6.22e), so τxz = tan θ · overburden
    // holds there only to the discretisation error, which must vanish as ΔZ² (Table 6.5, h = 18).
    let mismatch = |nodes: usize| {
        let mut p = thesis_case("6.5");
        p.geometry.nodes = nodes;
        let prof = solved(&p).profile().unwrap();
        let q0 = &prof.points[0];
        let tan_t = p.geometry.inclination.tan();
        (q0.tau_xz - tan_t * q0.overburden).abs() / (tan_t * q0.overburden)
    };
    let m: Vec<f64> = [73, 145, 289].into_iter().map(mismatch).collect();
    eprintln!("relative base x-momentum mismatch: {m:?}");
    for w in m.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!((1.8..=2.2).contains(&order), "order {order} from {m:?}");
    }
}

#[test]
fn base_conditions_of_eq_6_20() {
    for table in ["6.4", "6.5", "6.6"] {
        let (p, prof) = profile(table);
        let q0 = &prof.points[0];
        let tan_t = p.geometry.inclination.tan();
        // Eq. 6.20a: the base row is (τ̂ − τ̂_wall)/tan θ.
        let tau_wall = prof.base_wall_shear_stress.unwrap();
        let d = (q0.tau_xz - tau_wall).abs();
        assert!(d <= 2.0 * tan_t * TOL * p.stress_scale(), "{table}: τ − τ_wall = {d:.3e} Pa");
        // Eq. 6.20b: the base energy row is ( −q_s − wall flux ) · H/(ρ d Θ^{3/2} √T̂).
        let theta = p.temperature_scale();
        let flux_scale =
            p.geometry.density * p.geometry.diameter * theta.powf(1.5) * q0.temperature_hat.unwrap().sqrt()
                / p.depth();
        let d = (-q0.energy_flux.unwrap() - prof.base_wall_energy_flux.unwrap()).abs();
        assert!(d <= 2.0 * TOL * flux_scale, "{table}: −q_s − wall flux = {d:.3e} W/m²");
    }
}

#[test]
fn no_energy_flux_through_the_free_surface() {
    for table in ["6.4", "6.5", "6.6"] {
        let (p, prof) = profile(table);
        let top = prof.points.last().unwrap();
        let theta = p.temperature_scale();
        let flux_scale =
            p.geometry.density * p.geometry.diameter * theta.powf(1.5) * top.temperature_hat.unwrap().sqrt()
                / p.depth();
        let q = top.energy_flux.unwrap();
        assert!(q.abs() <= 2.0 * TOL * flux_scale, "{table}: q_s(H) = {q:.3e} W/m²");
        // Not trivially zero: the base flux is many orders larger.
        assert!(prof.points[0].energy_flux.unwrap().abs() > 1e6 * q.abs());
    }
}

#[test]
fn interior_energy_balance_of_eq_6_19c() {
    for table in ["6.4", "6.5", "6.6"] {
        let (p, prof) = profile(table);
        let FlowModel::StressCoefficient(m) = p.model else { unreachable!() };
        let kt = m.kinetic;
        let (rho, d) = (p.geometry.density, p.geometry.diameter);
        let n = prof.points.len();
        let dz = prof.points[1].height - prof.points[0].height;
        let slope = |f: &dyn Fn(Dual64) -> Dual64, v: f64| f(Dual64::from_re(v).derivative()).eps;
        // E_energy = K (P − dq/dz − Υ), K = h² d/(ρ (g d cos θ)^{3/2}).
        let k = p.geometry.depth_ratio.powi(2) * d / (rho * p.temperature_scale().powf(1.5));
        for i in 1..n - 1 {
            let (a, b, c) = (&prof.points[i - 1], &prof.points[i], &prof.points[i + 1]);
            let t = |q: &granflow_incline::ProfilePoint| q.temperature.unwrap();
            let (v, ti) = (b.solid_fraction, t(b));
            let dv = (c.solid_fraction - a.solid_fraction) / (2.0 * dz);
            let d2v = (c.solid_fraction - 2.0 * v + a.solid_fraction) / (dz * dz);
            let dt = (t(c) - t(a)) / (2.0 * dz);
            let d2t = (t(c) - 2.0 * ti + t(a)) / (dz * dz);
            let (g3, g4) = (kt.g3(v), kt.g4(v));
            let (dg3, dg4) = (slope(&|x| kt.g3(x), v), slope(&|x| kt.g4(x), v));
            let s = ti.sqrt();
            // −dq/dz for q = −ρ d (g3 √T T' + g4 T^{3/2} v'), expanded by the chain rule.
            let minus_dq = rho
                * d
                * (dg3 * dv * s * dt
                    + g3 * dt * dt / (2.0 * s)
                    + g3 * s * d2t
                    + dg4 * ti.powf(1.5) * dv * dv
                    + 1.5 * g4 * s * dt * dv
                    + g4 * ti.powf(1.5) * d2v);
            let production = b.collisional_shear_stress.unwrap() * b.shear_rate;
            let dissipation = rho / d * kt.g5(v) * ti.powf(1.5);
            let balance = production + minus_dq - dissipation;
            assert!(
                balance.abs() <= 2.0 * TOL / k + 1e-12 * dissipation,
                "{table} node {i}: P − dq/dz − Υ = {balance:.3e} W/m³ (Υ = {dissipation:.3e})"
            );
        }
    }
}

#[test]
fn rough_base_low_slip_dense_base_flat_base_large_slip_hot_base() {
    // Thesis Sec. 2.2.5 and 6.4.2.3: on the bumpy-rough base (Table 6.4, high specularity) low slip,
    // high solid fraction and low temperature at the base; on the flat-frictional bases (Tables 6.5,
    // 6.6, low specularity) large slip, low solid fraction and high temperature at the base.
    let argmax = |xs: Vec<f64>| xs.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).unwrap().0;
    let (_, rough) = profile("6.4");
    let n = rough.points.len();
    let slip = rough.slip_velocity_hat() / rough.surface_velocity_hat();
    assert!(slip < 0.05, "rough: slip/surface = {slip}");
    let vmax = argmax(rough.points.iter().map(|q| q.solid_fraction).collect());
    assert!(vmax <= n / 10, "rough: densest node {vmax} of {n}");
    let tmax = argmax(rough.points.iter().map(|q| q.temperature_hat.unwrap()).collect());
    assert!(tmax > 0, "rough: the base should not be the hottest node");
    for table in ["6.5", "6.6"] {
        let (_, flat) = profile(table);
        let slip = flat.slip_velocity_hat() / flat.surface_velocity_hat();
        assert!(slip > 0.1, "{table}: slip/surface = {slip}");
        let tmax = argmax(flat.points.iter().map(|q| q.temperature_hat.unwrap()).collect());
        assert_eq!(tmax, 0, "{table}: the base should be the hottest node");
        let vmax = argmax(flat.points.iter().map(|q| q.solid_fraction).collect());
        assert!(vmax > 0, "{table}: the base should not be the densest node");
        // More slip than on the rough base, relative to the surface velocity.
        assert!(slip > 5.0 * rough.slip_velocity_hat() / rough.surface_velocity_hat());
    }
}

#[test]
fn r1_and_r2_meet_the_thesis_tolerances_at_the_thesis_stopping_point() {
    // Tables 6.4–6.6 stop at R1 = 0.01 (6.4) or 0.001 (6.5, 6.6) and print R2 = 1.69e-6, 1.77e-7,
    // 2.03e-7 there. The Newton iterates pass those R1 values with R2 below the printed ones; the
    // converged R2 is far smaller. (A consistency check of the R1/R2 definitions, not a comparison
    // of solutions: the thesis's R2 depends on its damped iterates.)
    for (table, r1, r2) in [("6.4", 1e-2, 1.69e-6), ("6.5", 1e-3, 1.77e-7), ("6.6", 1e-3, 2.03e-7)] {
        let r = solved(&thesis_case(table));
        let at = r.report.scaled_residual_when_max_below(r1).unwrap();
        assert!(at < r2, "{table}: R2 = {at:.3e} when R1 < {r1}");
        assert!(r.report.residual_scaled < 1e-10, "{table}: final R2 = {:.3e}", r.report.residual_scaled);
    }
}

#[test]
fn an_unconverged_solve_is_not_a_profile() {
    let p = thesis_case("6.6");
    let options = SolverOptions { max_iterations: 1, continuation: false, ..SolverOptions::default() };
    let r = solve(&p, &options, None).unwrap();
    assert_eq!(r.report.outcome, Outcome::MaxIterations);
    let err = r.profile().unwrap_err().to_string();
    assert!(err.contains("max-iterations"), "{err}");
    // The last iterate stays available for diagnostics.
    assert!(r.last_iterate_profile().is_ok());
}

#[test]
fn no_steady_flow_outside_the_range_of_angles() {
    // Below φ_cs = 24.5° the frictional stress holds the layer (no flow); far above, no homogeneous
    // state has τ/σz = tan θ (the layer accelerates). Both are diagnosed, not returned as profiles.
    for (angle, word) in [(20.0, "does not flow"), (35.0, "accelerates")] {
        let mut p = thesis_case("6.4");
        p.geometry.inclination = f64::to_radians(angle);
        let err = solve(&p, &SolverOptions::default(), None).unwrap_err().to_string();
        assert!(err.contains("no steady fully developed flow") && err.contains(word), "{angle}°: {err}");
    }
}

#[test]
fn user_guess_from_a_profile_reconverges() {
    // A converged profile given back as the initial guess converges at once (0 or 1 iterations).
    let p = thesis_case("6.5");
    let r = solved(&p);
    let prof = r.profile().unwrap();
    let guess = granflow_incline::GuessProfile {
        z: prof.points.iter().map(|q| q.height_hat).collect(),
        solid_fraction: prof.points.iter().map(|q| q.solid_fraction).collect(),
        velocity: prof.points.iter().map(|q| q.velocity_hat).collect(),
        temperature: prof.points.iter().map(|q| q.temperature_hat.unwrap()).collect(),
    };
    let again = solve(&p, &SolverOptions::default(), Some(&guess)).unwrap();
    assert!(again.report.converged() && again.report.iterations <= 1, "{:?}", again.report);
    assert!(!again.report.automatic_guess);
    // A guess on another grid is interpolated and converges to the same solution.
    let mut fine = p;
    fine.geometry.nodes = 37;
    let r2 = solve(&fine, &SolverOptions::default(), Some(&guess)).unwrap();
    assert!(r2.report.converged(), "{:?}", r2.report);
    let bad = granflow_incline::GuessProfile { solid_fraction: vec![0.7; guess.z.len()], ..guess };
    let err = solve(&p, &SolverOptions::default(), Some(&bad)).unwrap_err().to_string();
    assert!(err.contains("initial guess") && err.contains("v_s"), "{err}");
}

#[test]
fn continuation_reaches_cases_the_direct_solve_misses() {
    // Table 6.4 at θ = 29°: no homogeneous state has τ/σz = tan 29° at the surface, so there is no
    // automatic guess there; continuation in θ from a shallower angle reaches a converged profile.
    let mut p = thesis_case("6.4");
    p.geometry.inclination = 29f64.to_radians();
    let direct = solve(&p, &SolverOptions { continuation: false, ..SolverOptions::default() }, None);
    assert!(direct.is_err(), "the direct solve should have no guess");
    let r = solved(&p);
    assert_eq!(r.report.continuation_parameter, Some("angle"));
    assert!(r.report.continuation_steps > 0);
    let prof = r.profile().unwrap();
    // Steeper is faster: the surface velocity at 29° exceeds that of the same case at 26°, both
    // solved here (the thesis gives no numeric û(1) to compare with: see the regression test below).
    let at_26 = solved(&thesis_case("6.4")).profile().unwrap().surface_velocity_hat();
    assert!(
        prof.surface_velocity_hat() > at_26,
        "û(1) at 29° = {} is not above û(1) at 26° = {at_26}",
        prof.surface_velocity_hat()
    );
}

/// Regression value from granflow itself, NOT a thesis number: û(1) of Table 6.4 (θ = 26°,
/// N = 40, h = 39) as this solver computed it (docs/incline.md, "Results for the thesis cases":
/// 6.445). The thesis prints no numeric profile (Fig. 6.8, the comparison with Silbert et al. 2001,
/// survives only as its caption, Table 6.4 lists parameters only, and Sec. 6.4.2.3.1 describes the
/// profiles in words), so no independent value exists; this guards against unnoticed changes of
/// the solution, not for agreement with the thesis.
/// Band: ±5e-4, the rounding of the four printed digits.
const GRANFLOW_REGRESSION_SURFACE_VELOCITY_TABLE_6_4: f64 = 6.445;

#[test]
fn table_6_4_surface_velocity_matches_granflows_own_regression_value() {
    let u1 = solved(&thesis_case("6.4")).profile().unwrap().surface_velocity_hat();
    assert!(
        (u1 - GRANFLOW_REGRESSION_SURFACE_VELOCITY_TABLE_6_4).abs() <= 5e-4,
        "Table 6.4 û(1) = {u1}: changed from granflow's own earlier result \
         {GRANFLOW_REGRESSION_SURFACE_VELOCITY_TABLE_6_4} (a regression value, not a thesis number)"
    );
}
