//! Stress coefficients of the thesis's model (Eq. 6.9d–f, 6.12b, 6.15–6.17) with a fast F1 root
//! that starts from a hint, for use inside Newton iterations.
//!
//! `granflow_rheology::StressCoefficient::coefficients` finds the smallest root F1 of Eq. 6.16 by
//! a bracketing scan of (0, 1) on every call (READING.md #7), about 70 µs; the inclined-flow
//! solver needs the coefficients at N nodes for every Newton trial point, where the root moves
//! little from the previous iterate. This module re-states the residual of Eq. 6.16 on top of the
//! crate's public API (β1 of Eq. 6.15, the kinetic functions, the CSL) and finds the root by
//! Newton's method in ln F1 from the previous root, falling back to the crate's scan when there
//! is no hint or Newton does not converge on an upward crossing. Written here, not in
//! `granflow-rheology`, only because that crate is owned elsewhere; it is a candidate to move
//! there (`StressCoefficient::coefficients_with_hint`).
//!
//! Branch safety: Eq. 6.16 written as G(F1) = RHS − β1 starts at G(0⁺) = −β1 < 0 and has in
//! general two roots in (0, 1), the smallest crossing upward (G' > 0) and the second downward.
//! A Newton iterate that stays where G' > 0 and converges therefore lands on the physical branch;
//! an iterate that meets G' ≤ 0 or X ≤ 0 is abandoned for the scan. The solver verifies the
//! converged profile once more with the crate's scan ([`collisional_fraction_scan`]).
//!
//! Derivatives: F1 carries exact derivatives through `num_dual::implicit_derivative` of the same
//! residual, as in the rheology crate.

use std::f64::consts::LN_10;

use granflow_rheology::kinetic::solid_fraction;
use granflow_rheology::{Scalar, StressCoefficient, StressCoefficients};
use num_dual::{Dual, Dual64, implicit_derivative};

use crate::error::{Result, is_positive};

/// Residual G = RHS(Eq. 6.16) − β1 and X = √ρ γ̇d τxz − β2 τ^f I*_cs √τxz (Eq. 6.16 is real
/// only for X > 0), at a trial F1.
struct F1Eval<T> {
    residual: T,
    x: T,
}

fn min_re<D: Scalar>(a: D, b: D) -> D {
    if a.re() <= b.re() { a } else { b }
}

/// e_cs of Eq. 6.12b for e < e* (the bound e* is then inactive).
fn critical_void_ratio<T: Scalar>(m: &StressCoefficient, f1: T, v: T) -> T {
    (-f1 + 1.0) / (v - f1 * m.random_loose_solid_fraction()) - 1.0
}

/// β2 = (1 − F1) 10^{(e − e_cs)/λ} (Eq. 6.9e).
fn beta2<T: Scalar>(m: &StressCoefficient, f1: T, e: T, e_cs: T) -> T {
    (-f1 + 1.0) * ((e - e_cs) * (LN_10 / m.critical_state.lambda)).exp()
}

/// Eq. 6.16 at a trial F1 (the same expression as the rheology crate's, generic so that the
/// f64 Newton, the dual Newton derivative and the implicit derivative share it).
fn f1_eval<T: Scalar>(m: &StressCoefficient, f1: T, e: T, gd: T, density: f64) -> F1Eval<T> {
    let kt = &m.kinetic;
    let v = solid_fraction(e);
    let v_star = T::from(m.random_loose_solid_fraction());
    let beta1 = m.beta1(e, gd);
    let e_cs = critical_void_ratio(m, f1, v);
    let b2 = beta2(m, f1, e, e_cs);
    let tau_f = m.critical_state.frictional_shear_stress(e);
    let (g2, g5) = (kt.g2(v), kt.g5(v));
    let g2_c = min_re(kt.g2(v_star), g2);
    let g5_c = min_re(kt.g5(v_star), g5);
    // β1 τ^{k/c} with T of Eq. 6.14: β1^{3/2} ρ g2^{3/2} g5^{-1/2} (γ̇d)².
    let tau_kc = (beta1 * g2).powf(1.5) / g5.sqrt() * gd * gd * density;
    let tau = b2 * tau_f + tau_kc;
    let x = gd * tau * density.sqrt() - b2 * tau_f * m.quasi_static_inertial_number * tau.sqrt();
    let rhs = (f1.powf(2.0 / 3.0) * g2_c * g5).cbrt() * x.powf(4.0 / 9.0)
        / (g2 * g5_c.powf(1.0 / 9.0) * (gd * gd * density).powf(2.0 / 3.0));
    F1Eval { residual: rhs - beta1, x }
}

/// The smallest root of Eq. 6.16 by the rheology crate's bracketing scan (the reference).
pub(crate) fn collisional_fraction_scan(
    m: &StressCoefficient,
    void_ratio: f64,
    shear_velocity: f64,
    density: f64,
) -> Result<f64> {
    Ok(m.collisional_fraction_f64(void_ratio, shear_velocity, density)?)
}

/// Newton's method in y = ln F1 from `hint`; `None` when it leaves the region where G' > 0 and
/// X > 0, or does not converge in 40 steps.
fn newton_from_hint(m: &StressCoefficient, e: f64, gd: f64, density: f64, hint: f64) -> Option<f64> {
    if !(hint > 0.0 && hint < 1.0) {
        return None;
    }
    let mut y = hint.ln();
    for _ in 0..40 {
        let f1 = Dual64::from_re(y.exp()).derivative();
        let ev = f1_eval(m, f1, Dual64::from(e), Dual64::from(gd), density);
        let (g, dg_df1) = (ev.residual.re, ev.residual.eps);
        if !is_positive(ev.x.re) || !g.is_finite() || !dg_df1.is_finite() {
            return None;
        }
        let dg_dy = dg_df1 * f1.re;
        if !is_positive(dg_dy) {
            return None;
        }
        let step = (g / dg_dy).clamp(-1.0, 1.0);
        y -= step;
        if y >= 0.0 {
            return None;
        }
        if step.abs() <= 1e-10 {
            // Quadratic convergence: after a step below 1e-10 the error in ln F1 is at round-off.
            // The crossing is upward (dG/dy > 0 at the last iterate).
            return Some(y.exp());
        }
    }
    None
}

/// The smallest root F1 ∈ (0, 1) of Eq. 6.16 at (e, γ̇d) for e < e*: Newton from `hint` when
/// given, the rheology crate's scan otherwise or when Newton fails.
pub(crate) fn collisional_fraction(
    m: &StressCoefficient,
    e: f64,
    gd: f64,
    density: f64,
    hint: Option<f64>,
) -> Result<f64> {
    if let Some(f1) = hint.and_then(|h| newton_from_hint(m, e, gd, density, h)) {
        return Ok(f1);
    }
    collisional_fraction_scan(m, e, gd, density)
}

/// Stress coefficients at (e, γ̇d) given the real part of F1 (from [`collisional_fraction`] or
/// the scan), with exact derivatives through the implicit F1 (Eq. 6.15, 6.16, 6.12b, 6.9e, 6.17).
/// For e ≥ e* the flow is purely collisional: F1 = 1, β1 = 1, β2 = 0, β3 = 1 (READING.md #8).
pub(crate) fn coefficients_at_root<D: Scalar>(
    m: &StressCoefficient,
    void_ratio: D,
    shear_velocity: D,
    density: f64,
    f1_re: f64,
) -> StressCoefficients<D> {
    if void_ratio.re() >= m.random_loose_void_ratio {
        return StressCoefficients {
            beta1: D::one(),
            beta2: D::zero(),
            beta3: D::one(),
            collisional_fraction: D::one(),
            critical_void_ratio: D::from(m.random_loose_void_ratio),
        };
    }
    let f1: D = implicit_derivative::<_, D, [Dual<D>; 2]>(
        |f1, p: &[Dual<D>; 2]| f1_eval(m, f1, p[0], p[1], density).residual,
        f1_re,
        &[void_ratio, shear_velocity],
    );
    let kt = &m.kinetic;
    let v = solid_fraction(void_ratio);
    let v_star = D::from(m.random_loose_solid_fraction());
    let beta1 = m.beta1(void_ratio, shear_velocity);
    let e_cs = critical_void_ratio(m, f1, v);
    let b2 = beta2(m, f1, void_ratio, e_cs);
    let x = f1_eval(m, f1, void_ratio, shear_velocity, density).x;
    let (g1, g2, g5) = (kt.g1(v), kt.g2(v), kt.g5(v));
    let g1_c = min_re(kt.g1(v_star), g1);
    let g5_c = min_re(kt.g5(v_star), g5);
    // Eq. 6.17.
    let beta3 = f1.cbrt() * g1_c * g5 * x.powf(2.0 / 3.0)
        / (beta1 * g1 * g2 * g5_c.powf(2.0 / 3.0) * shear_velocity * shear_velocity * density);
    StressCoefficients { beta1, beta2: b2, beta3, collisional_fraction: f1, critical_void_ratio: e_cs }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use granflow_rheology::presets::preset;
    use granflow_rheology::{ModelKind, Rheology};
    use num_dual::DualStruct;

    fn table_6_4() -> StressCoefficient {
        match preset("table-6.4").unwrap().build(ModelKind::StressCoefficient).unwrap() {
            Rheology::StressCoefficient(m) => m,
            other => panic!("{other:?}"),
        }
    }

    /// States of the inclined-flow range: v_s 0.53–0.58, γ̇d 1e-3–0.3 m/s.
    fn states() -> Vec<(f64, f64)> {
        let mut s = Vec::new();
        for &e in &[0.72, 0.76, 0.8, 0.83, 0.86, 0.88, 0.895] {
            for &gd in &[1e-3, 1e-2, 0.03, 0.1, 0.3] {
                s.push((e, gd));
            }
        }
        s
    }

    #[test]
    fn hinted_root_equals_the_crates_scan() {
        // The reference is the rheology crate's bracketing scan; hints are the root perturbed by
        // factors 0.5 and 2 (a Newton step moves states by far less).
        let m = table_6_4();
        let rho = 2500.0;
        let mut checked = 0;
        for (e, gd) in states() {
            let Ok(reference) = m.collisional_fraction_f64(e, gd, rho) else { continue };
            for factor in [0.5, 0.9, 1.0, 1.1, 2.0] {
                let hint = (reference * factor).min(0.999);
                let f1 = collisional_fraction(&m, e, gd, rho, Some(hint)).unwrap();
                // Both are the same simple root to round-off (bisection to adjacent floats vs Newton).
                assert_relative_eq!(f1, reference, max_relative = 1e-12);
                checked += 1;
            }
        }
        assert!(checked > 100, "{checked}");
    }

    #[test]
    fn coefficients_and_derivatives_equal_the_crates() {
        let m = table_6_4();
        let rho = 2500.0;
        for (e, gd) in states() {
            let Ok(reference) = m.coefficients(Dual64::from_re(e).derivative(), Dual64::from(gd), rho) else {
                continue;
            };
            let f1 = collisional_fraction(&m, e, gd, rho, None).unwrap();
            let mine = coefficients_at_root(&m, Dual64::from_re(e).derivative(), Dual64::from(gd), rho, f1);
            for (a, b) in [
                (mine.beta1, reference.beta1),
                (mine.beta2, reference.beta2),
                (mine.beta3, reference.beta3),
                (mine.collisional_fraction, reference.collisional_fraction),
            ] {
                assert_relative_eq!(a.re, b.re, max_relative = 1e-12, epsilon = 1e-300);
                assert_relative_eq!(a.eps, b.eps, max_relative = 1e-9, epsilon = 1e-12);
            }
            let ref_g = m.coefficients(Dual64::from(e), Dual64::from_re(gd).derivative(), rho).unwrap();
            let mine_g = coefficients_at_root(&m, Dual64::from(e), Dual64::from_re(gd).derivative(), rho, f1);
            assert_relative_eq!(mine_g.beta3.eps, ref_g.beta3.eps, max_relative = 1e-9, epsilon = 1e-12);
            assert_relative_eq!(mine_g.beta2.eps, ref_g.beta2.eps, max_relative = 1e-9, epsilon = 1e-12);
            let _ = mine_g.beta1.re();
        }
    }

    #[test]
    fn bad_hints_fall_back_to_the_scan() {
        let m = table_6_4();
        let (e, gd) = (0.83, 0.1);
        let reference = m.collisional_fraction_f64(e, gd, 2500.0).unwrap();
        for hint in [f64::NAN, -1.0, 0.0, 1.0, 0.999_999, 1e-300] {
            let f1 = collisional_fraction(&m, e, gd, 2500.0, Some(hint)).unwrap();
            assert_relative_eq!(f1, reference, max_relative = 1e-12);
        }
    }
}
