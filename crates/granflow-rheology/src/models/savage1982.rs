//! Savage (1982) additive model: frictional critical-state stresses plus Lun et al. (1984)
//! kinetic/collisional stresses (thesis Sec. 6.2.1, Eq. 6.1–6.3, Table 6.1).
//!
//! Source: S. B. Savage (1982), *Granular flows down rough inclines — review and extension*, in
//! Mechanics of Granular Materials (Jenkins & Satake, eds.), 261–282; as formulated in the thesis.
//! Only the kinetic/collisional shear work produces fluctuation energy (Johnson & Jackson 1987),
//! so the temperature is that of pure collisional flow, T = (g2/g5)(γ̇d)² (Eq. 6.2n), at every state.

use serde::{Deserialize, Serialize};

use super::{check_flow_inputs, finite, finite_positive};
use crate::Scalar;
use crate::critical_state::CriticalStateLine;
use crate::error::Result;
use crate::kinetic::{KineticParams, solid_fraction};
use crate::state::{ModelState, Regime};

/// Parameters of the Savage (1982) model.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Savage1982 {
    /// Kinetic-theory parameters v_s^m and ε.
    pub kinetic: KineticParams,
    /// Critical state line Γ, λ and μ_cs of the frictional part.
    pub critical_state: CriticalStateLine,
}

impl Savage1982 {
    /// Checks every parameter.
    pub fn validate(&self) -> Result<()> {
        self.kinetic.validate()?;
        self.critical_state.validate()
    }

    /// State at void ratio e, shear velocity γ̇d (m/s) and particle density ρ (kg/m³).
    ///
    /// σz = σz^f + ρ g1 T (Eq. 6.1b, 6.2a, 6.3a), τxz = μ_cs σz^f + ρ g2 γ̇d √T (Eq. 6.1c, 6.2b,
    /// 6.3b), T = (g2/g5)(γ̇d)² (Eq. 6.2n).
    pub fn state<D: Scalar>(&self, void_ratio: D, shear_velocity: D, density: f64) -> Result<ModelState<D>> {
        self.validate()?;
        self.kinetic.check_void_ratio(void_ratio.re())?;
        check_flow_inputs(shear_velocity, density)?;
        let (e, gd) = (void_ratio.re(), shear_velocity.re());
        let kt = &self.kinetic;
        let v = solid_fraction(void_ratio);
        let t = finite("granular_temperature", kt.homogeneous_temperature(v, shear_velocity), e, gd)?;
        let sigma_f = self.critical_state.frictional_normal_stress(void_ratio);
        let tau_f = sigma_f * self.critical_state.friction;
        let sigma_c = kt.g1(v) * t * density;
        let tau_c = kt.g2(v) * shear_velocity * t.sqrt() * density;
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
            coefficients: None,
            regime: Regime::from_collisional_share((sigma_c / sigma_z).re()),
        })
    }
}
