//! The inverses of shear tests (`Rheology::void_ratio_at_stress`, `shear_velocity_at_stress`)
//! against closed forms where the model has one (Savage 1982 and μ(I) solved by hand below), round
//! trips for every model, the jump of the stress-coefficient model at e*, the two branches of
//! kinetic theory, and the errors.

mod common;

use common::{FRAMEWORK_GD, RHO, linspace, model, thesis_models};
use granflow_rheology::kinetic::{solid_fraction, void_ratio};
use granflow_rheology::{InverseSearch, ModelKind, MuI, Rheology, RheologyError};
use num_dual::{Dual64, DualStruct};

#[test]
fn round_trips_over_the_framework_grid_for_every_model() {
    // The states span e ≤ 1.3 and 0.0247 ≤ γ̇d ≤ 10 m/s; the default search (e ≤ 19, 10⁻⁹ ≤ γ̇d ≤
    // 10⁴ m/s, 40 points a decade) costs the stress-coefficient model ~20 ms an inverse, so this
    // sweep searches a smaller box more coarsely (the default is exercised by the other tests).
    let search = InverseSearch {
        max_void_ratio: 2.0,
        min_shear_velocity: 1e-5,
        max_shear_velocity: 1e3,
        points_per_decade: 12,
        ..InverseSearch::default()
    };
    for m in thesis_models() {
        let breaks = m.void_ratio_discontinuities();
        for gd in FRAMEWORK_GD {
            for e in linspace(m.min_void_ratio() + 0.005, m.max_void_ratio().min(1.3), 20) {
                if breaks.iter().any(|b| (e - b).abs() < 0.01) {
                    continue;
                }
                let Ok(s) = m.state(e, gd, RHO) else { continue };
                let sol = m.void_ratio_at_stress_in(s.sigma_z, gd, RHO, &search).expect("void ratio");
                assert!(
                    (sol.void_ratio - e).abs() < 1e-9,
                    "{} e = {e}, γ̇d = {gd}: got {}",
                    m.kind(),
                    sol.void_ratio
                );
                let sol = m.shear_velocity_at_stress_in(e, s.sigma_z, RHO, &search).expect("shear velocity");
                // γ̇d is resolved to 10⁻¹⁴/(∂ln σz/∂ln γ̇d) relative; ≥ 10⁻⁴ here.
                assert!(
                    (sol.shear_velocity / gd - 1.0).abs() < 1e-8,
                    "{} e = {e}, γ̇d = {gd}: got {}",
                    m.kind(),
                    sol.shear_velocity
                );
            }
        }
    }
}

#[test]
fn savage_1982_inverses_match_the_closed_form() {
    // σz = 10^((Γ−e)/λ) + ρ g1 g2/g5 (γ̇d)² (Eq. 6.1b, 6.2a, 6.2n, 6.3a) solved for γ̇d by hand.
    let m = model("table-6.1", ModelKind::Savage1982);
    let Rheology::Savage1982(p) = m else { unreachable!() };
    let kt = p.kinetic;
    for e in [0.66, 0.7, 0.75, 0.8, 0.9, 1.1] {
        let v = solid_fraction(e);
        let sigma_f = 10f64.powf((0.85 - e) / 0.027);
        for sigma in [1e3, 3e4, 1e6, 1e8] {
            let expected = ((sigma - sigma_f) / (RHO * kt.g1(v) * kt.g2(v) / kt.g5(v))).sqrt();
            match m.shear_velocity_at_stress(e, sigma, RHO) {
                Ok(sol) => {
                    assert!((sol.shear_velocity / expected - 1.0).abs() < 1e-10, "e = {e}, σz = {sigma}")
                }
                Err(RheologyError::NoState { reason, .. }) => {
                    assert!(sigma <= sigma_f, "e = {e}, σz = {sigma} > σf = {sigma_f}: {reason}");
                    assert!(reason.contains("rate-independent"), "{reason}");
                }
                Err(other) => panic!("{other}"),
            }
        }
    }
}

#[test]
fn mu_i_inverses_match_the_closed_form() {
    // I = γ̇d √(ρ/σz) and the linear dilatancy law v_s = φmax − (φmax − φmin) I (Jop et al. 2006;
    // GDR MiDi 2004) give e and γ̇d in closed form.
    let m = Rheology::MuI(MuI::JOP_2006);
    let p = MuI::JOP_2006;
    for gd in [0.01, 0.1, 1.0] {
        for sigma in [1e2, 1e4, 1e6] {
            let i = gd * (RHO / sigma).sqrt();
            if i > 1.0 {
                continue; // beyond the dilatancy law's range (v_s < φ_min)
            }
            let v = p.max_solid_fraction - (p.max_solid_fraction - p.min_solid_fraction) * i;
            let sol = m.void_ratio_at_stress(sigma, gd, RHO).expect("inverse");
            assert!((sol.void_ratio - void_ratio(v)).abs() < 1e-12, "γ̇d = {gd}, σz = {sigma}");
        }
    }
    for e in [0.7, 0.8, 1.0] {
        let i = (p.max_solid_fraction - solid_fraction(e)) / (p.max_solid_fraction - p.min_solid_fraction);
        let sol = m.shear_velocity_at_stress(e, 5e3, RHO).expect("inverse");
        assert!((sol.shear_velocity / (i * (5e3f64 / RHO).sqrt()) - 1.0).abs() < 1e-12, "e = {e}");
    }
}

#[test]
fn a_target_inside_the_jump_at_e_star_has_no_state_and_says_why() {
    let m = model("table-6.3", ModelKind::StressCoefficient);
    let gd: f64 = 0.0247;
    let above = m.state(0.85, gd, RHO).expect("e*").sigma_z; // pure kinetic theory
    let below = m.state(0.849, gd, RHO).expect("below e*").sigma_z;
    assert!(below > above);
    let inside = 0.5 * (above + below);
    match m.void_ratio_at_stress(inside, gd, RHO) {
        Err(RheologyError::NoState { reason, .. }) => {
            assert!(reason.contains("jumps") && reason.contains("e*"), "{reason}")
        }
        other => panic!("expected NoState, got {other:?}"),
    }
    // Either side of the jump is found on the right side of e*.
    let e_hi = m.void_ratio_at_stress(0.999 * above, gd, RHO).expect("above").void_ratio;
    let e_lo = m.void_ratio_at_stress(below, gd, RHO).expect("below").void_ratio;
    assert!(e_hi >= 0.85 && e_lo < 0.8499 && (e_lo - 0.849).abs() < 1e-9, "{e_lo} {e_hi}");
}

#[test]
fn kinetic_theory_has_a_dilute_branch_and_the_dense_root_is_returned() {
    // σz(e) of kinetic theory has a minimum (g1 g2/g5 ∝ 1/v_s as v_s → 0; near e ≈ 8 for Table 6.1):
    // a target above it is met twice. The returned root has ∂σz/∂e < 0, the other ∂σz/∂e > 0.
    let m = model("table-6.1", ModelKind::Savage1982);
    let search = InverseSearch { max_void_ratio: 100.0, ..InverseSearch::default() };
    let target = m.state(30.0, 1.0, RHO).expect("dilute").sigma_z;
    let sol = m.void_ratio_at_stress_in(target, 1.0, RHO, &search).expect("inverse");
    assert_eq!(sol.other_void_ratios.len(), 1, "{:?}", sol.other_void_ratios);
    let (dense, dilute) = (sol.void_ratio, sol.other_void_ratios[0]);
    assert!((dilute - 30.0).abs() < 1e-8 && dense < 8.0, "{dense} {dilute}");
    let slope =
        |e: f64| m.state(Dual64::from_re(e).derivative(), Dual64::from(1.0), RHO).expect("state").sigma_z.eps;
    assert!(slope(dense) < 0.0 && slope(dilute) > 0.0);
    assert!((m.state(dense, 1.0, RHO).expect("dense").sigma_z / target - 1.0).abs() < 1e-12);
    // With the default search (e ≤ 19) only the dense root is in range.
    assert!(m.void_ratio_at_stress(target, 1.0, RHO).expect("inverse").other_void_ratios.is_empty());
}

#[test]
fn bad_inputs_and_unreachable_targets_are_named_errors() {
    let m = model("table-6.3", ModelKind::StressCoefficient);
    for (sigma, gd, name) in [
        (0.0, 1.0, "sigma_z"),
        (-1.0, 1.0, "sigma_z"),
        (f64::NAN, 1.0, "sigma_z"),
        (1e4, 0.0, "shear_velocity"),
    ] {
        match m.void_ratio_at_stress(sigma, gd, RHO) {
            Err(RheologyError::InvalidState { name: n, .. }) => assert_eq!(n, name),
            other => panic!("{other:?}"),
        }
    }
    assert!(matches!(
        m.void_ratio_at_stress(1e4, 1.0, -5.0),
        Err(RheologyError::InvalidState { name: "density", .. })
    ));
    match m.shear_velocity_at_stress(0.5, 1e4, RHO) {
        Err(RheologyError::InvalidState { name, .. }) => assert_eq!(name, "void_ratio"),
        other => panic!("{other:?}"),
    }
    // Below the smallest σz kinetic theory reaches at this γ̇d on e ≤ 19: the message gives the range.
    match m.void_ratio_at_stress(1e-3, 0.0247, RHO) {
        Err(RheologyError::NoState { reason, .. }) => assert!(reason.contains("ranges over"), "{reason}"),
        other => panic!("{other:?}"),
    }
    // Below the rate-independent stress of e = 0.7: no shear velocity gives it.
    match m.shear_velocity_at_stress(0.7, 1e3, RHO) {
        Err(RheologyError::NoState { reason, .. }) => {
            assert!(reason.contains("rate-independent"), "{reason}")
        }
        other => panic!("{other:?}"),
    }
    let bad = InverseSearch { points_per_decade: 1, ..InverseSearch::default() };
    assert!(
        m.void_ratio_at_stress_in(1e4, 1.0, RHO, &bad).unwrap_err().to_string().contains("points_per_decade")
    );
    // The solution's derivative has the f64 value as real part.
    let sol =
        m.void_ratio_at_stress(Dual64::from_re(1e4).derivative(), Dual64::from(1.0), RHO).expect("inverse");
    assert!(
        (sol.void_ratio.re() - m.void_ratio_at_stress(1e4, 1.0, RHO).expect("f64").void_ratio).abs() < 1e-14
    );
}
