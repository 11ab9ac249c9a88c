//! Savage (1982) additive model: frictional critical-state stresses plus Lun et al. (1984)
//! kinetic/collisional stresses (thesis Sec. 6.2.1, Eq. 6.1–6.3, Table 6.1).
//!
//! Source: S. B. Savage (1982), *Granular flows down rough inclines — review and extension*, in
//! Mechanics of Granular Materials (Jenkins & Satake, eds.), 261–282; as formulated in the thesis.
//! Only the kinetic/collisional shear work produces fluctuation energy (Johnson & Jackson 1987),
//! so the temperature is that of pure collisional flow, T = (g2/g5)(γ̇d)² (Eq. 6.2n), at every state.

use serde::{Deserialize, Serialize};

use super::{assemble_state, check_flow_inputs};
use crate::Scalar;
use crate::critical_state::CriticalStateLine;
use crate::error::Result;
use crate::kinetic::{KineticParams, solid_fraction};
use crate::state::ModelState;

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
        let v = solid_fraction(void_ratio);
        let t = self.kinetic.homogeneous_temperature(v, shear_velocity);
        assemble_state(&self.kinetic, &self.critical_state, void_ratio, shear_velocity, density, t, None)
    }
}
