//! Property tests over the valid state and parameter space of every model: no panic, no NaN,
//! finite positive stresses and temperatures, parts that add up, or a clear error naming what is
//! wrong. Also arbitrary (invalid, non-finite) inputs, and the inverses of shear tests.

mod common;

use granflow_rheology::kinetic::DENSEST_PACKING;
use granflow_rheology::{
    Beta1Params, CriticalStateLine, InverseSearch, KineticParams, Louge2003, ModelState, MuI, Regime,
    Rheology, RheologyError, Savage1982, Savage1998, StressCoefficient,
};
use num_dual::Dual64;
use proptest::prelude::*;

fn kinetic() -> impl Strategy<Value = KineticParams> {
    (0.3f64..=DENSEST_PACKING, 0.05f64..=1.0)
        .prop_map(|(max_solid_fraction, restitution)| KineticParams { max_solid_fraction, restitution })
}

fn csl() -> impl Strategy<Value = CriticalStateLine> {
    (0.3f64..1.5, 0.005f64..0.2, 0.0f64..1.5).prop_map(|(gamma, lambda, friction)| CriticalStateLine {
        gamma,
        lambda,
        friction,
    })
}

fn stress_coefficient() -> impl Strategy<Value = StressCoefficient> {
    (
        kinetic(),
        csl(),
        0.01f64..1.0,
        -7.0f64..-2.0,
        (0.001f64..0.1, 0.0f64..1000.0, 0.0f64..1.5, 0.0f64..5.0, 0.005f64..0.1),
    )
        .prop_map(|(kinetic, critical_state, above, log_i, (m1, m2, m3, m4, m5))| StressCoefficient {
            kinetic,
            critical_state,
            random_loose_void_ratio: kinetic.min_void_ratio() + above,
            quasi_static_inertial_number: 10f64.powf(log_i),
            beta1: Beta1Params { m1, m2, m3, m4, m5 },
        })
}

fn mu_i() -> impl Strategy<Value = MuI> {
    (0.0f64..1.0, 0.0f64..1.0, 0.01f64..1.0, 0.45f64..DENSEST_PACKING, 0.1f64..0.9).prop_map(
        |(ms, dm, i0, phi_max, f)| MuI {
            static_friction: ms,
            limit_friction: ms + dm,
            reference_inertial_number: i0,
            max_solid_fraction: phi_max,
            min_solid_fraction: f * phi_max,
        },
    )
}

fn any_model() -> impl Strategy<Value = Rheology> {
    prop_oneof![
        (kinetic(), csl()).prop_map(|(kinetic, critical_state)| Rheology::Savage1982(Savage1982 {
            kinetic,
            critical_state
        })),
        (kinetic(), csl())
            .prop_map(|(kinetic, critical_state)| Rheology::Louge2003(Louge2003 { kinetic, critical_state })),
        (0.3f64..=DENSEST_PACKING, 0.001f64..4.0, 0.3f64..1.5, 0.005f64..0.2).prop_map(
            |(vm, ad, gamma, lambda)| {
                Rheology::Savage1998(Savage1998 { max_solid_fraction: vm, ad_product: ad, gamma, lambda })
            }
        ),
        stress_coefficient().prop_map(Rheology::StressCoefficient),
        mu_i().prop_map(Rheology::MuI),
    ]
}

/// A void ratio inside the model's range: e^m + 10^u, clipped to its upper bound.
fn void_ratio_in(m: &Rheology, u: f64) -> f64 {
    (m.min_void_ratio() + 10f64.powf(u)).min(m.max_void_ratio())
}

/// Every property of a state. `strict`: inputs in the physical range, where τxz and T must be
/// positive (τxz = 0 only for a frictionless μ(I)); otherwise they may underflow to 0 at extreme
/// inputs, but σz > 0 and nothing is NaN or infinite.
fn check_state(m: &Rheology, s: &ModelState<f64>, strict: bool) -> Result<(), TestCaseError> {
    prop_assert!(s.sigma_z.is_finite() && s.sigma_z > 0.0, "σz = {}", s.sigma_z);
    let frictionless_mu_i = matches!(m, Rheology::MuI(p) if p.limit_friction == 0.0);
    let tau_positive = s.tau_xz > 0.0 || frictionless_mu_i || !strict;
    prop_assert!(s.tau_xz.is_finite() && s.tau_xz >= 0.0 && tau_positive, "τxz = {}", s.tau_xz);
    let mu = s.friction_coefficient();
    prop_assert!(mu.is_finite() && mu >= 0.0);
    if let Some(t) = s.granular_temperature {
        prop_assert!(t.is_finite() && t >= 0.0 && (t > 0.0 || !strict), "T = {t}");
    } else {
        prop_assert!(matches!(m, Rheology::MuI(_)));
    }
    for part in [
        s.frictional_normal_stress,
        s.collisional_normal_stress,
        s.frictional_shear_stress,
        s.collisional_shear_stress,
    ]
    .into_iter()
    .flatten()
    {
        prop_assert!(part.is_finite() && part >= 0.0, "part {part}");
    }
    if let (Some(f), Some(c)) = (s.frictional_normal_stress, s.collisional_normal_stress) {
        prop_assert!(((f + c) / s.sigma_z - 1.0).abs() < 1e-12);
        let share = c / s.sigma_z;
        prop_assert_eq!(s.regime, Regime::from_collisional_share(share));
    }
    if let (Some(f), Some(c)) = (s.frictional_shear_stress, s.collisional_shear_stress) {
        prop_assert!(((f + c) / s.tau_xz - 1.0).abs() < 1e-12);
    }
    if let Some(c) = s.coefficients {
        for x in [c.beta1, c.beta2, c.beta3, c.collisional_fraction, c.critical_void_ratio] {
            prop_assert!(x.is_finite());
        }
        prop_assert!(c.collisional_fraction > 0.0 && c.collisional_fraction <= 1.0);
        prop_assert!(c.beta1 >= 1.0 && c.beta2 >= 0.0 && c.beta3 > 0.0);
    }
    Ok(())
}

/// Every error names a quantity or a reason (never an empty message).
fn check_error(err: &RheologyError) -> Result<(), TestCaseError> {
    let msg = err.to_string();
    prop_assert!(!msg.is_empty());
    match err {
        RheologyError::InvalidParameter { name, .. } | RheologyError::InvalidState { name, .. } => {
            prop_assert!(msg.contains(name))
        }
        RheologyError::NonFinite { name, .. } => prop_assert!(msg.contains(name)),
        RheologyError::InvalidPatch { key, .. } => prop_assert!(msg.contains(key.as_str())),
        RheologyError::NoCollisionalFraction { reason, .. } | RheologyError::NoState { reason, .. } => {
            prop_assert!(!reason.is_empty())
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1500))]

    #[test]
    fn valid_inputs_give_finite_positive_states_or_a_named_error(
        m in any_model(), u in -6.0f64..1.3, log_gd in -6.0f64..3.0, rho in 100.0f64..20000.0,
    ) {
        let e = void_ratio_in(&m, u);
        match m.state(e, 10f64.powf(log_gd), rho) {
            Ok(s) => check_state(&m, &s, true)?,
            Err(err) => {
                check_error(&err)?;
                // With valid parameters and inputs only these can fail: no root of Eq. 6.16, ε = 1
                // (Louge: no dissipation), an overflow named as non-finite.
                let allowed = matches!(err, RheologyError::NoCollisionalFraction { .. }
                    | RheologyError::NonFinite { .. } | RheologyError::NoState { .. });
                prop_assert!(allowed, "{}", err);
            }
        }
    }

    #[test]
    fn arbitrary_inputs_never_panic_or_return_nan(
        m in any_model(), e in proptest::num::f64::ANY, gd in proptest::num::f64::ANY, rho in proptest::num::f64::ANY,
    ) {
        match m.state(e, gd, rho) {
            Ok(s) => check_state(&m, &s, false)?,
            Err(err) => check_error(&err)?,
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    #[test]
    fn the_void_ratio_inverse_recovers_the_stable_state(
        m in any_model(), u in -3.0f64..0.8, log_gd in -2.0f64..1.5,
    ) {
        let (e, gd) = (void_ratio_in(&m, u), 10f64.powf(log_gd));
        let Ok(s) = m.state(e, gd, common::RHO) else { return Ok(()) };
        // d ln σz/de at the original state and at any e.
        let slope = |e: f64| m.state(Dual64::from_re(e).derivative(), Dual64::from(gd), common::RHO)
            .map(|d| d.sigma_z.eps / d.sigma_z.re)
            .unwrap_or(f64::NAN);
        let search = InverseSearch { points_per_decade: 20, ..InverseSearch::default() };
        match m.void_ratio_at_stress_in(s.sigma_z, gd, common::RHO, &search) {
            Ok(sol) => {
                prop_assert!((sol.state.sigma_z / s.sigma_z - 1.0).abs() < 1e-8);
                // The answer is stable (∂σz/∂e ≤ 0, to round-off at a fold) ...
                prop_assert!(slope(sol.void_ratio) <= 1e-6, "slope {} at e = {}", slope(sol.void_ratio), sol.void_ratio);
                // ... and, if the original state is stable, the first such crossing is at or below
                // it, up to the conditioning of the inverse: σz is resolved to ~10⁻¹⁴ relative,
                // i.e. e to 10⁻¹⁴/|∂ln σz/∂e|.
                let k = slope(e);
                if k < 0.0 {
                    let tol = 1e-9 * e + 1e-13 / k.abs();
                    prop_assert!(sol.void_ratio <= e + tol, "{} > {} (+{tol})", sol.void_ratio, e);
                }
            }
            // A state exists, so only a jump met first, or a state on the unstable side only, may
            // stop the search; the message must say which.
            Err(err) => {
                let msg = err.to_string();
                prop_assert!(msg.contains("jumps") || (msg.contains("∂σz/∂e > 0") && slope(e) >= 0.0), "{}", msg);
            }
        }
    }

    #[test]
    fn the_shear_velocity_inverse_recovers_the_stable_state(
        m in any_model(), u in -3.0f64..0.8, log_gd in -2.0f64..1.5,
    ) {
        let (e, gd) = (void_ratio_in(&m, u), 10f64.powf(log_gd));
        let Ok(s) = m.state(e, gd, common::RHO) else { return Ok(()) };
        // d ln σz/d ln γ̇d at γ̇d.
        let slope = |g: f64| m.state(Dual64::from(e), Dual64::from_re(g).derivative(), common::RHO)
            .map(|d| d.sigma_z.eps * g / d.sigma_z.re)
            .unwrap_or(f64::NAN);
        let search = InverseSearch { points_per_decade: 20, ..InverseSearch::default() };
        match m.shear_velocity_at_stress_in(e, s.sigma_z, common::RHO, &search) {
            Ok(sol) => {
                prop_assert!((sol.state.sigma_z / s.sigma_z - 1.0).abs() < 1e-8);
                prop_assert!(slope(sol.shear_velocity) >= -1e-6, "slope {} at γ̇d = {}", slope(sol.shear_velocity), sol.shear_velocity);
                // As above: γ̇d is resolved to 10⁻¹⁴/|∂ln σz/∂ln γ̇d| relative, which is coarse where
                // σz is almost all rate-independent.
                let k = slope(gd);
                if k > 0.0 {
                    let tol = gd * (1e-9 + 1e-13 / k);
                    prop_assert!(sol.shear_velocity <= gd + tol, "{} > {gd} (+{tol})", sol.shear_velocity);
                }
            }
            Err(err) => {
                let msg = err.to_string();
                prop_assert!(msg.contains("jumps") || (msg.contains("∂σz/∂γ̇d < 0") && slope(gd) <= 0.0), "{}", msg);
            }
        }
    }
}
