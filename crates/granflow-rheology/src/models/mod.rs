//! The constitutive models, one file each, and their common input checks.

pub mod louge2003;
pub mod mu_i;
pub mod savage1982;
pub mod savage1998;
pub mod stress_coefficient;

use crate::Scalar;
use crate::critical_state::CriticalStateLine;
use crate::error::{Bounds, Result, RheologyError, check_state};
use crate::kinetic::{KineticParams, solid_fraction};
use crate::state::{ModelState, Regime, StressCoefficients};

/// The state at a given granular temperature T, with the thesis's stress coefficients where
/// given (Eq. 6.9): σz = β2 σz^f + β3 ρ g1 T, τxz = β2 μ_cs σz^f + β1 ρ g2 γ̇d √T. Without
/// coefficients this is the additive state of Savage (1982) and Louge (2003), σz = σz^f + ρ g1 T
/// (Eq. 6.1b, 6.2a, 6.3a), τxz = μ_cs σz^f + ρ g2 γ̇d √T (Eq. 6.1c, 6.2b, 6.3b); those two models
/// differ only in T (Eq. 6.2n against the root of Eq. 6.5b). With coefficients, T is Eq. 6.14.
pub(crate) fn assemble_state<D: Scalar>(
    kinetic: &KineticParams,
    critical_state: &CriticalStateLine,
    void_ratio: D,
    shear_velocity: D,
    density: f64,
    temperature: D,
    coefficients: Option<StressCoefficients<D>>,
) -> Result<ModelState<D>> {
    let (e, gd) = (void_ratio.re(), shear_velocity.re());
    let v = solid_fraction(void_ratio);
    let t = finite("granular_temperature", temperature, e, gd)?;
    let mut sigma_f = critical_state.frictional_normal_stress(void_ratio);
    let mut tau_f = sigma_f * critical_state.friction;
    let mut sigma_c = kinetic.g1(v) * t * density;
    let mut tau_c = kinetic.g2(v) * shear_velocity * t.sqrt() * density;
    if let Some(c) = coefficients {
        sigma_f *= c.beta2;
        tau_f *= c.beta2;
        sigma_c *= c.beta3;
        tau_c *= c.beta1;
    }
    let sigma_z = finite_positive("sigma_z", sigma_f + sigma_c, e, gd)?;
    let tau_xz = finite("tau_xz", tau_f + tau_c, e, gd)?;
    Ok(ModelState {
        sigma_z,
        tau_xz,
        granular_temperature: Some(t),
        frictional_normal_stress: Some(sigma_f),
        collisional_normal_stress: Some(sigma_c),
        frictional_shear_stress: Some(tau_f),
        collisional_shear_stress: Some(tau_c),
        coefficients,
        regime: Regime::from_collisional_share((sigma_c / sigma_z).re()),
    })
}

/// Checks the state inputs common to every model: γ̇d > 0 m/s and ρ > 0 kg/m³, both finite.
///
/// Only flowing states are defined (γ̇d > 0): the quasi-static limit is approached as γ̇d → 0⁺.
pub(crate) fn check_flow_inputs<D: Scalar>(shear_velocity: D, density: f64) -> Result<()> {
    check_state("shear_velocity", shear_velocity.re(), 0.0, f64::INFINITY, Bounds::Open, "m/s")?;
    check_state("density", density, 0.0, f64::INFINITY, Bounds::Open, "kg/m³")
}

/// Turns a non-finite result into an error naming it.
pub(crate) fn finite<D: Scalar>(name: &'static str, x: D, e: f64, gd: f64) -> Result<D> {
    if x.re().is_finite() {
        Ok(x)
    } else {
        Err(RheologyError::NonFinite { name, void_ratio: e, shear_velocity: gd })
    }
}

/// Like [`finite`], and also rejects σz ≤ 0: at extreme inputs (e.g. ρ ~ 10⁻¹³⁵ kg/m³) every part of
/// σz can underflow to 0, and μ = τxz/σz and I = γ̇d √(ρ/σz) would then be NaN or infinite.
pub(crate) fn finite_positive<D: Scalar>(name: &'static str, x: D, e: f64, gd: f64) -> Result<D> {
    if x.re().is_finite() && x.re() > 0.0 {
        Ok(x)
    } else {
        Err(RheologyError::NonFinite { name, void_ratio: e, shear_velocity: gd })
    }
}

/// Smaller of two values by their real parts (for the `min(·,·)` of Eq. 6.12, 6.16, 6.17).
pub(crate) fn min_re<D: Scalar>(a: D, b: D) -> D {
    if a.re() <= b.re() { a } else { b }
}

#[cfg(test)]
mod tests {
    use crate::{RheologyError, Savage1998};

    #[test]
    fn underflowing_stress_is_an_error_not_a_nan_friction() {
        // Found by the property test `arbitrary_inputs_never_panic_or_return_nan`: σz underflowed
        // to 0 and the state was returned, with μ = 0/0.
        let m = Savage1998 { max_solid_fraction: 0.3, ad_product: 0.001, gamma: 0.3, lambda: 0.005 };
        match m.state(4.8e17, 1.1e-195, 3.3e-135) {
            Err(RheologyError::NonFinite { name, .. }) => assert_eq!(name, "sigma_z"),
            other => panic!("expected an error, got {other:?}"),
        }
    }
}
