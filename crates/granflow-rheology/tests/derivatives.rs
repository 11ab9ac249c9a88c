//! Exact derivatives from num-dual against central finite differences, for every model, for the
//! outputs σz, τxz, μ and T with respect to e and γ̇d, including through the implicit roots (T of
//! Louge's cubic Eq. 6.5b, F1 of Eq. 6.16) and through the inverses of shear tests.
//!
//! Tolerance: a central difference with step h = 10⁻⁶·x has truncation error ~h² f'''/6 (≲ 10⁻⁸
//! relative for these smooth functions) and round-off ~ε|f|/h, which matters where f ≫ x f' (a
//! large rate-independent stress with a small rate-dependent part). AD and FD must agree to
//! 10⁻⁶|f'| + 10 ε|f|/h (10⁻⁴ relative for second derivatives, differences of first derivatives).

mod common;

use common::{FRAMEWORK_GD, RHO, central, thesis_models};
use granflow_rheology::Rheology;
use num_dual::{Dual2_64, Dual64, DualStruct};

/// (σz, τxz, μ, T) of a state.
fn outputs(m: &Rheology, e: f64, gd: f64) -> [f64; 4] {
    let s = m.state(e, gd, RHO).expect("state");
    [s.sigma_z, s.tau_xz, s.friction_coefficient(), s.granular_temperature.unwrap_or(0.0)]
}

fn close(ad: f64, fd: f64, tol: f64) -> bool {
    (ad - fd).abs() <= tol * ad.abs().max(fd.abs()) + 1e-300
}

/// AD vs FD with the round-off bound of a central difference of a function of size `f` at step `h`.
fn close_fd(ad: f64, fd: f64, f: f64, h: f64) -> bool {
    (ad - fd).abs() <= 1e-6 * ad.abs().max(fd.abs()) + 10.0 * f64::EPSILON * f.abs() / h
}

/// Void ratios where each model has states away from its discontinuities.
fn void_ratios(m: &Rheology) -> Vec<f64> {
    let lo = m.min_void_ratio() + 0.01;
    let hi = m.max_void_ratio().min(1.3);
    let breaks = m.void_ratio_discontinuities();
    (0..=12)
        .map(|k| lo + (hi - lo) * k as f64 / 12.0)
        .filter(|e| breaks.iter().all(|b| (e - b).abs() > 0.005))
        .collect()
}

#[test]
fn first_derivatives_of_every_model_match_finite_differences() {
    for m in thesis_models() {
        let mut checked = 0;
        for gd in FRAMEWORK_GD {
            for e in void_ratios(&m) {
                let Ok(de) = m.state(Dual64::from_re(e).derivative(), Dual64::from(gd), RHO) else {
                    continue;
                };
                let dg = m.state(Dual64::from(e), Dual64::from_re(gd).derivative(), RHO).expect("dual state");
                let ad_e = [
                    de.sigma_z.eps,
                    de.tau_xz.eps,
                    de.friction_coefficient().eps,
                    de.granular_temperature.map_or(0.0, |t| t.eps),
                ];
                let ad_g = [
                    dg.sigma_z.eps,
                    dg.tau_xz.eps,
                    dg.friction_coefficient().eps,
                    dg.granular_temperature.map_or(0.0, |t| t.eps),
                ];
                let (he, hg) = (1e-6 * e, 1e-6 * gd);
                let f = outputs(&m, e, gd);
                for k in 0..4 {
                    let fd_e = central(|x| outputs(&m, x, gd)[k], e, he);
                    let fd_g = central(|x| outputs(&m, e, x)[k], gd, hg);
                    let what = ["σz", "τxz", "μ", "T"][k];
                    assert!(
                        close_fd(ad_e[k], fd_e, f[k], he),
                        "{} ∂{what}/∂e at e = {e}, γ̇d = {gd}: AD {} FD {fd_e}",
                        m.kind(),
                        ad_e[k]
                    );
                    assert!(
                        close_fd(ad_g[k], fd_g, f[k], hg),
                        "{} ∂{what}/∂γ̇d at e = {e}, γ̇d = {gd}: AD {} FD {fd_g}",
                        m.kind(),
                        ad_g[k]
                    );
                }
                // The dual evaluation has the f64 value as its real part.
                assert!(close(de.sigma_z.re(), outputs(&m, e, gd)[0], 1e-13));
                checked += 1;
            }
        }
        assert!(checked >= 40, "{}: only {checked} states", m.kind());
    }
}

#[test]
fn second_derivatives_match_finite_differences_of_first_derivatives() {
    // Dual2 carries second derivatives through the implicit F1 and T (num-dual's implicit_derivative
    // takes one Newton step per order).
    for m in thesis_models() {
        for &(e, gd) in &[(0.75, 0.443), (0.8, 2.5), (0.7, 0.0247), (1.0, 1.0)] {
            let s2 = m.state(Dual2_64::from_re(e).derivative(), Dual2_64::from(gd), RHO).expect("state");
            let first = |x: f64| {
                m.state(Dual64::from_re(x).derivative(), Dual64::from(gd), RHO).expect("state").sigma_z.eps
            };
            let fd = central(first, e, 1e-5 * e);
            assert!(
                close(s2.sigma_z.v2, fd, 1e-4),
                "{} ∂²σz/∂e² at e = {e}: AD {} FD {fd}",
                m.kind(),
                s2.sigma_z.v2
            );
            assert!(close(s2.sigma_z.v1, first(e), 1e-12));
        }
    }
}

#[test]
fn derivatives_of_the_inverses_match_finite_differences() {
    for m in thesis_models() {
        for &(sigma, gd) in &[(1e4, 1.0), (500.0, 0.247), (3e5, 2.5)] {
            let sol = m
                .void_ratio_at_stress(Dual64::from_re(sigma).derivative(), Dual64::from(gd), RHO)
                .expect("inverse");
            let e_of = |s: f64, g: f64| m.void_ratio_at_stress(s, g, RHO).expect("inverse").void_ratio;
            let fd = central(|s| e_of(s, gd), sigma, 1e-6 * sigma);
            assert!(
                close(sol.void_ratio.eps, fd, 1e-5),
                "{} ∂e/∂σz: AD {} FD {fd}",
                m.kind(),
                sol.void_ratio.eps
            );
            let sol_g = m
                .void_ratio_at_stress(Dual64::from(sigma), Dual64::from_re(gd).derivative(), RHO)
                .expect("inverse");
            let fd = central(|g| e_of(sigma, g), gd, 1e-6 * gd);
            assert!(
                close(sol_g.void_ratio.eps, fd, 1e-5),
                "{} ∂e/∂γ̇d: AD {} FD {fd}",
                m.kind(),
                sol_g.void_ratio.eps
            );
            // Implicit-function theorem: ∂e/∂σz = 1/(∂σz/∂e) at the solved state.
            let de = m
                .state(Dual64::from_re(sol.void_ratio.re()).derivative(), Dual64::from(gd), RHO)
                .expect("state");
            assert!(close(sol.void_ratio.eps, 1.0 / de.sigma_z.eps, 1e-9));
            assert!(de.sigma_z.eps < 0.0, "{}: the returned root is on the dense branch", m.kind());
        }
        let e = 0.8;
        let sol = m
            .shear_velocity_at_stress(Dual64::from(e), Dual64::from_re(2e4).derivative(), RHO)
            .expect("inverse");
        let gd_of = |s: f64| m.shear_velocity_at_stress(e, s, RHO).expect("inverse").shear_velocity;
        let fd = central(gd_of, 2e4, 2e-2);
        assert!(
            close(sol.shear_velocity.eps, fd, 1e-5),
            "{} ∂γ̇d/∂σz: AD {} FD {fd}",
            m.kind(),
            sol.shear_velocity.eps
        );
    }
}
