//! The collisional limit of the models against Lun et al. (1984) kinetic theory (thesis Eq. 6.2):
//! the stress-coefficient model is pure kinetic theory for e ≥ e* (Sec. 6.3.2;
//! docs/thesis-conventions.md, "Purely collisional states, e ≥ e*"), and the granular temperature
//! grows as (γ̇d)² in collisional flow (Bagnold scaling; thesis Eq. 5.4, 6.2n). The kinetic-theory
//! reference is evaluated here from g1, g2, g5 directly, not through any model.

mod common;

use common::{FRAMEWORK_GD, RHO, linspace, model, table_6_3};
use granflow_rheology::kinetic::solid_fraction;
use granflow_rheology::{ModelKind, Regime, Rheology};

#[test]
fn stress_coefficient_model_is_pure_kinetic_theory_for_e_at_or_above_e_star() {
    // Sweep e from e* = 0.85 (included: the switch of Eq. 6.15 is 0 at e = e*;
    // docs/thesis-conventions.md, "The β1 switch at e = e*") to 1.5.
    let m = table_6_3();
    let kt = m.kinetic;
    for e in linspace(0.85, 1.5, 65) {
        for gd in FRAMEWORK_GD {
            let s = m.state(e, gd, RHO).expect("state");
            let c = s.coefficients.expect("coefficients");
            assert_eq!((c.beta1, c.beta2, c.beta3, c.collisional_fraction), (1.0, 0.0, 1.0, 1.0));
            assert_eq!(c.critical_void_ratio, m.random_loose_void_ratio);
            let v = solid_fraction(e);
            let t = kt.g2(v) / kt.g5(v) * gd * gd;
            // Same formulas evaluated in a different order: round-off only.
            let rel = |a: f64, b: f64| (a / b - 1.0).abs();
            assert!(rel(s.granular_temperature.expect("T"), t) < 1e-13, "T at e = {e}, γ̇d = {gd}");
            assert!(rel(s.sigma_z, RHO * kt.g1(v) * t) < 1e-13, "σz at e = {e}, γ̇d = {gd}");
            assert!(rel(s.tau_xz, RHO * kt.g2(v) * gd * t.sqrt()) < 1e-13, "τxz at e = {e}, γ̇d = {gd}");
            assert_eq!(s.frictional_normal_stress, Some(0.0));
            assert_eq!(s.regime, Regime::Collisional);
        }
    }
}

#[test]
fn the_model_is_not_smoothed_at_e_star() {
    // docs/thesis-conventions.md, "The β1 switch at e = e*": just below e* the model is intermediate
    // (β1 > 1) or has no state (no root of Eq. 6.16 on a thin band), at e* it is pure kinetic
    // theory: σz jumps.
    let m = table_6_3();
    let e_star = m.random_loose_void_ratio;
    for gd in FRAMEWORK_GD {
        let at = m.state(e_star, gd, RHO).expect("at e*").sigma_z;
        let below = m.state(e_star - 0.002, gd, RHO).expect("below e*");
        assert!(below.coefficients.expect("c").beta1 > 1.0);
        assert!(below.sigma_z > at * 1.001, "γ̇d = {gd}: σz {} just below e* vs {at} at e*", below.sigma_z);
    }
}

/// T(2γ̇d)/T(γ̇d)/4 − 1 at (e, γ̇d).
fn quadratic_defect(m: &Rheology, e: f64, gd: f64) -> f64 {
    let t = |gd: f64| m.state(e, gd, RHO).expect("state").granular_temperature.expect("T");
    t(2.0 * gd) / t(gd) / 4.0 - 1.0
}

#[test]
fn temperature_grows_as_the_square_of_the_shear_velocity_in_collisional_flow() {
    // Exact (to round-off) wherever T = f(e)(γ̇d)² by construction: Savage (1982) at every state
    // (Eq. 6.2n), Savage (1998) at every state (Eq. 6.4d–e), stress-coefficient for e ≥ e*.
    let s82 = model("table-6.1", ModelKind::Savage1982);
    let s98 = model("table-6.2", ModelKind::Savage1998);
    let sc = model("table-6.3", ModelKind::StressCoefficient);
    for gd in FRAMEWORK_GD {
        for e in linspace(0.65, 1.3, 13) {
            assert!(quadratic_defect(&s82, e, gd).abs() < 1e-13, "savage1982 e = {e}");
            assert!(quadratic_defect(&s98, e, gd).abs() < 1e-13, "savage1998 e = {e}");
        }
        for e in linspace(0.85, 1.3, 9) {
            assert!(quadratic_defect(&sc, e, gd).abs() < 1e-13, "stress-coefficient e = {e}");
        }
    }
    // Louge (2003): frictional work adds to the production (Eq. 6.5b), so T/(γ̇d)² is constant only
    // as far as the frictional shear stress is negligible. First-order perturbation of the cubic
    // (tests/louge2003.rs) gives T/T_Savage − 1 ≈ τ^f/τ^{k/c}, which falls as γ̇d grows; so in the
    // collisional regime |defect| ≤ τ^f/τ^{k/c} at γ̇d (an analytic bound, with 10 % margin for the
    // second-order term).
    let louge = model("table-6.1", ModelKind::Louge2003);
    let mut checked = 0;
    for gd in FRAMEWORK_GD {
        for e in linspace(0.65, 1.3, 65) {
            let s = louge.state(e, gd, RHO).expect("state");
            if s.regime != Regime::Collisional {
                continue;
            }
            let ratio = s.frictional_shear_stress.expect("τf") / s.collisional_shear_stress.expect("τc");
            let defect = quadratic_defect(&louge, e, gd);
            assert!(
                defect.abs() <= 1.1 * ratio + 1e-13,
                "louge e = {e}, γ̇d = {gd}: {defect} vs τf/τc {ratio}"
            );
            checked += 1;
        }
    }
    assert!(checked > 200, "only {checked} collisional Louge states");
}
