//! Savage (1998) model (thesis Sec. 6.2.2, Eq. 6.4, Table 6.2).
//!
//! Source: S. B. Savage (1998), *Analyses of slow high-concentration flows of granular
//! materials*, J. Fluid Mech. 377:1–26, as written in the thesis: σz = σz^f + ρ v_s (1 + 2G) T
//! (Eq. 6.4a–b), τxz = (A d/(β √T)) σz γ̇ (Eq. 6.4c), T = A/(D β²) (γ̇d)² (Eq. 6.4d), β of Eq. 6.4e.
//! The frictional normal stress is the CSL of Eq. 6.3a, as the thesis does for high stresses.
//!
//! The coefficients A and D are given only graphically (Sec. 6.2.2; docs/thesis-conventions.md,
//! "A and D of Savage (1998)"). Substituting 6.4d into
//! 6.4c gives τxz = √(AD) σz at every state, and substituting 6.4e into 6.4d gives
//! T = [G (1 + π/8 (G⁻² + 2G⁻¹ + 1))]² (γ̇d)² / ((1 + 2G)² π A D): the model depends on A and D only
//! through their product, which is therefore its parameter (`ad_product`).

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use super::{check_flow_inputs, finite, finite_positive};
use crate::Scalar;
use crate::critical_state::CriticalStateLine;
use crate::error::{Bounds, Result, check_max_solid_fraction, check_param, check_state};
use crate::kinetic::{solid_fraction, void_ratio};
use crate::state::{ModelState, Regime};

/// Parameters of the Savage (1998) model.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Savage1998 {
    /// Maximum solid volume fraction v_s^m in G (Eq. 6.4b), dimensionless, in (0, 0.7405].
    pub max_solid_fraction: f64,
    /// Product A·D of Savage's coefficients, dimensionless, > 0; the bulk friction is √(AD).
    /// Table 6.2's φ_cs = 23° corresponds to A·D = tan²23°.
    pub ad_product: f64,
    /// Γ of the CSL (Eq. 6.3a), dimensionless.
    pub gamma: f64,
    /// λ of the CSL (Eq. 6.3a), dimensionless, > 0.
    pub lambda: f64,
}

impl Savage1998 {
    /// Checks every parameter.
    pub fn validate(&self) -> Result<()> {
        check_max_solid_fraction(self.max_solid_fraction)?;
        check_param("ad_product", self.ad_product, 0.0, f64::INFINITY, Bounds::Open, "")?;
        self.csl().validate()
    }

    fn csl(&self) -> CriticalStateLine {
        CriticalStateLine { gamma: self.gamma, lambda: self.lambda, friction: self.ad_product.sqrt() }
    }

    /// Bulk friction coefficient √(AD), the same at every state.
    pub fn friction_coefficient(&self) -> f64 {
        self.ad_product.sqrt()
    }

    /// G = v_s (16 − 7 v_s)/(16 (1 − v_s/v_s^m)²) (Eq. 6.4b).
    pub fn g<D: Scalar>(&self, v: D) -> D {
        let w = -(v / self.max_solid_fraction) + 1.0;
        v * (-(v * 7.0) + 16.0) / (w * w * 16.0)
    }

    /// State at void ratio e, shear velocity γ̇d (m/s) and particle density ρ (kg/m³).
    pub fn state<D: Scalar>(
        &self,
        void_ratio_e: D,
        shear_velocity: D,
        density: f64,
    ) -> Result<ModelState<D>> {
        self.validate()?;
        let e_min = void_ratio(self.max_solid_fraction);
        check_state("void_ratio", void_ratio_e.re(), e_min, f64::INFINITY, Bounds::Open, "")?;
        check_flow_inputs(shear_velocity, density)?;
        let (e, gd) = (void_ratio_e.re(), shear_velocity.re());
        let v = solid_fraction(void_ratio_e);
        let g = self.g(v);
        let one_2g = g * 2.0 + 1.0;
        let bracket = g * ((g * g).recip() + g.recip() * 2.0 + 1.0) * (PI / 8.0) + g;
        // T = [G(1 + π/8(G⁻² + 2G⁻¹ + 1))]² (γ̇d)² / ((1 + 2G)² π AD), from Eq. 6.4d–e.
        let t =
            bracket * bracket * shear_velocity * shear_velocity / (one_2g * one_2g * (PI * self.ad_product));
        let t = finite("granular_temperature", t, e, gd)?;
        let sigma_f = self.csl().frictional_normal_stress(void_ratio_e);
        let sigma_c = v * one_2g * t * density;
        let sigma_z = finite_positive("sigma_z", sigma_f + sigma_c, e, gd)?;
        let tau_xz = sigma_z * self.friction_coefficient();
        Ok(ModelState {
            sigma_z,
            tau_xz,
            granular_temperature: Some(t),
            frictional_normal_stress: Some(sigma_f),
            collisional_normal_stress: Some(sigma_c),
            frictional_shear_stress: None,
            collisional_shear_stress: None,
            coefficients: None,
            regime: Regime::from_collisional_share((sigma_c / sigma_z).re()),
        })
    }
}
