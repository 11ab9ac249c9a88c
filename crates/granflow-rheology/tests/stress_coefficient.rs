//! The thesis's stress-coefficient model (Sec. 6.3, Eq. 6.6–6.17, Table 6.3) at solved states,
//! over the framework's grid of states and over random states (proptest).
//!
//! Independent checks (identities that follow from the model's definitions, evaluated here from
//! the kinetic functions and the solved F1, not from the model's own β3 or energy code):
//!
//! - docs/thesis-conventions.md, "A check identity for β3": from Eq. 6.9d, 6.9f and 6.14 with
//!   T_c = g2(e*)/g5(e*) (γ̇_c d)², β3 = (g1(e*)/g1(e)) √(β1 g2(e) g5(e)/(g2(e*) g5(e*))); at a
//!   root of Eq. 6.16 this must equal the model's β3 of Eq. 6.17.
//! - Eq. 6.13c: γ̇d τxz = β2 τ^f(e) γ̇*_cs d + β1 τ^{k/c}(e, γ̇d) γ̇_c d, with γ̇*_cs d = I*_cs √(τxz/ρ)
//!   and γ̇_c d recovered from β1 via Eq. 6.9d.
//! - Eq. 6.11: v_s = (1 − F1) v_s^cs + F1 v_s^c with v_s^c = v_s* (Eq. 6.10) and v_s^cs = 1/(1 + e_cs).
//! - Eq. 6.9e: β2 = (1 − F1) 10^{(e − e_cs)/λ}; Eq. 6.9b–c: the parts add up to σz and τxz.
//!
//! Tolerance 10⁻⁹ relative: F1 is bisected to adjacent floats, and the identities amplify its
//! round-off through powers up to 4/9 and 10^{(e−e_cs)/λ} (λ = 0.027): ~10⁻¹² observed.

mod common;

use common::{FRAMEWORK_GD, RHO, linspace, table_6_3};
use granflow_rheology::StressCoefficient;
use granflow_rheology::kinetic::solid_fraction;
use proptest::prelude::*;

/// Checks every identity at (e, γ̇d) of model `m` (e < e*); returns Err for a state without a
/// root of Eq. 6.16 (allowed: the thin band below e* and I < I*_cs).
fn check_identities(m: &StressCoefficient, e: f64, gd: f64) -> Result<(), String> {
    let s = m.state(e, gd, RHO).map_err(|err| err.to_string())?;
    let c = s.coefficients.expect("coefficients");
    let kt = &m.kinetic;
    let (v, vs) = (solid_fraction(e), m.random_loose_solid_fraction());
    let rel = |a: f64, b: f64| ((a - b) / b).abs();
    let ctx = format!("e = {e}, γ̇d = {gd}");
    // The β3 identity (docs/thesis-conventions.md, "A check identity for β3").
    let identity = kt.g1(vs) / kt.g1(v) * (c.beta1 * kt.g2(v) * kt.g5(v) / (kt.g2(vs) * kt.g5(vs))).sqrt();
    assert!(rel(c.beta3, identity) < 1e-9, "{ctx}: β3 {} vs identity {identity}", c.beta3);
    // Eq. 6.13c.
    let t = s.granular_temperature.expect("T");
    let tau_f_e = m.critical_state.frictional_shear_stress(e);
    let tau_kc_e = RHO * kt.g2(v) * gd * t.sqrt();
    let gd_cs = m.quasi_static_inertial_number * (s.tau_xz / RHO).sqrt();
    let (g2c, g5c) = (kt.g2(vs), kt.g5(vs));
    let gd_c =
        (c.beta1 * kt.g2(v) * gd * t.sqrt() / (c.collisional_fraction * g2c * (g2c / g5c).sqrt())).sqrt();
    let rhs = c.beta2 * tau_f_e * gd_cs + c.beta1 * tau_kc_e * gd_c;
    assert!(rel(gd * s.tau_xz, rhs) < 1e-9, "{ctx}: Eq. 6.13c {} vs {rhs}", gd * s.tau_xz);
    // Eq. 6.11 and the bounds of Eq. 6.12b.
    let f1 = c.collisional_fraction;
    assert!(f1 > 0.0 && f1 < 1.0, "{ctx}: F1 = {f1}");
    let v_cs = 1.0 / (1.0 + c.critical_void_ratio);
    assert!(rel((1.0 - f1) * v_cs + f1 * vs, v) < 1e-12, "{ctx}: Eq. 6.11");
    assert!(c.critical_void_ratio <= m.random_loose_void_ratio, "{ctx}: e_cs > e*");
    // Eq. 6.9e and the parts of Eq. 6.9b–c.
    let beta2 = (1.0 - f1) * 10f64.powf((e - c.critical_void_ratio) / m.critical_state.lambda);
    assert!(rel(c.beta2, beta2) < 1e-12, "{ctx}: β2");
    assert!(c.beta1 >= 1.0 && c.beta3 > 0.0);
    let sigma_f = s.frictional_normal_stress.expect("σf");
    let sigma_c = s.collisional_normal_stress.expect("σc");
    assert!(
        rel(sigma_f + sigma_c, s.sigma_z) < 1e-15
            && rel(sigma_f, c.beta2 * 10f64.powf((0.85 - e) / 0.027)) < 1e-12
    );
    let tau_sum = s.frictional_shear_stress.expect("τf") + s.collisional_shear_stress.expect("τc");
    assert!(rel(tau_sum, s.tau_xz) < 1e-15);
    Ok(())
}

#[test]
fn identities_hold_over_the_framework_grid() {
    // Every intermediate state of the framework (e from e^m to e*, the seven γ̇d of Fig. 6.7) at
    // steps of 0.0025 in e.
    let m = table_6_3();
    let (mut solved, mut no_root) = (0, 0);
    for gd in FRAMEWORK_GD {
        for e in linspace(0.6425, 0.8475, 82) {
            match check_identities(&m, e, gd) {
                Ok(()) => solved += 1,
                Err(msg) => {
                    assert!(msg.contains("Eq. 6.16"), "{msg}");
                    no_root += 1
                }
            }
        }
    }
    // Only the thin band just below e* has no root at these γ̇d; none falls on this grid.
    assert_eq!((solved, no_root), (7 * 83, 0));
}

#[test]
fn the_physical_branch_of_f1_falls_towards_zero_with_the_shear_velocity() {
    // docs/thesis-conventions.md, "The root of Eq. 6.16 for F1": the smallest root is the branch
    // connected to F1 → 0 as γ̇d → 0. The branch ends at the quasi-static–intermediate boundary,
    // where X of Eq. 6.16 reaches 0 (γ̇d√(ρ/τxz) → I*_cs);
    // within a few I*_cs of it the I*_cs term makes F1 turn up again (e.g. e = 0.66: minimum
    // F1 ≈ 8·10⁻⁵ at I ≈ 2 I*_cs). Away from it, for γ̇d√(ρ/τxz) ≥ 10 I*_cs, F1 falls monotonically
    // with γ̇d to below 10⁻³.
    let m = table_6_3();
    for e in [0.66, 0.72, 0.78, 0.84] {
        let mut prev = f64::INFINITY;
        for k in 0..=120 {
            let gd = 10f64.powf(1.0 - 0.05 * k as f64);
            let s = m.state(e, gd, RHO).expect("state away from the boundary");
            if gd * (RHO / s.tau_xz).sqrt() < 10.0 * m.quasi_static_inertial_number {
                break;
            }
            let f1 = s.coefficients.expect("c").collisional_fraction;
            assert!(f1 < prev, "e = {e}: F1 = {f1} not below {prev} at γ̇d = {gd}");
            prev = f1;
        }
        assert!(prev < 1e-3, "e = {e}: smallest F1 reached {prev}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    #[test]
    fn identities_hold_at_random_states(e in 0.6394f64..0.8499, log_gd in -2.0f64..1.3) {
        let m = table_6_3();
        let gd = 10f64.powf(log_gd);
        match check_identities(&m, e, gd) {
            Ok(()) => {}
            // No root is a legitimate, named outcome (never NaN).
            Err(msg) => prop_assert!(msg.contains("Eq. 6.16"), "{}", msg),
        }
    }

    #[test]
    fn identities_hold_for_other_parameter_sets(
        e_star in 0.75f64..1.0, i_star in 1e-6f64..1e-3, m2 in 10.0f64..500.0, m5 in 0.02f64..0.05,
        frac in 0.05f64..0.95, log_gd in -1.5f64..1.0,
    ) {
        let base = table_6_3();
        let m = StressCoefficient {
            random_loose_void_ratio: e_star,
            quasi_static_inertial_number: i_star,
            beta1: granflow_rheology::Beta1Params { m2, m5, ..base.beta1 },
            ..base
        };
        let e_min = m.kinetic.min_void_ratio();
        let e = e_min + frac * (e_star - e_min);
        match check_identities(&m, e, 10f64.powf(log_gd)) {
            Ok(()) => {}
            Err(msg) => prop_assert!(msg.contains("Eq. 6.16"), "{}", msg),
        }
    }
}
