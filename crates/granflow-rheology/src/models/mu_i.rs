//! μ(I) rheology with a linear dilatancy law, for comparison with the kinetic-theory models.
//!
//! Friction: μ(I) = μ_s + (μ_2 − μ_s)/(I_0/I + 1) (Jop, Forterre & Pouliquen 2006, *A constitutive
//! law for dense granular flows*, Nature 441:727–730, Eq. 2). Dilatancy: the solid fraction
//! decreases linearly with I, v_s = φ_max − (φ_max − φ_min) I (GDR MiDi 2004, Eur. Phys. J. E
//! 14:341, Sec. 4; Forterre & Pouliquen 2008, Annu. Rev. Fluid Mech. 40:1–24, Sec. 3.2), so a
//! state (e, γ̇d) fixes I = (φ_max − v_s)/(φ_max − φ_min), then σz = ρ (γ̇d/I)² and τxz = μ(I) σz.
//! The model has no granular temperature.

use serde::{Deserialize, Serialize};

use super::{check_flow_inputs, finite_positive};
use crate::Scalar;
use crate::error::{Bounds, Result, check_max_solid_fraction, check_param, check_state};
use crate::kinetic::{solid_fraction, void_ratio};
use crate::state::{ModelState, Regime};

/// Parameters of the μ(I) rheology. [`MuI::JOP_2006`] gives the glass-bead values of Jop et al.
/// (2006) with φ_max = 0.6, φ_min = 0.4 (Forterre & Pouliquen 2008).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MuI {
    /// μ_s: friction coefficient in the quasi-static limit I → 0, dimensionless, ≥ 0.
    pub static_friction: f64,
    /// μ_2: limiting friction coefficient as I → ∞, dimensionless, ≥ μ_s.
    pub limit_friction: f64,
    /// I_0: inertial number at which μ is halfway between μ_s and μ_2, dimensionless, > 0.
    pub reference_inertial_number: f64,
    /// φ_max: solid fraction of the dilatancy law at I = 0, dimensionless, in (φ_min, 0.7405].
    pub max_solid_fraction: f64,
    /// φ_min: solid fraction of the dilatancy law at I = 1, dimensionless, in (0, φ_max).
    pub min_solid_fraction: f64,
}

impl MuI {
    /// Jop, Forterre & Pouliquen (2006) glass beads: μ_s = tan 20.9°, μ_2 = tan 32.76°, I_0 = 0.279;
    /// dilatancy φ_max = 0.6, φ_min = 0.4.
    pub const JOP_2006: MuI = MuI {
        static_friction: 0.381_862_867_418_718_8,
        limit_friction: 0.643_468_384_858_460_7,
        reference_inertial_number: 0.279,
        max_solid_fraction: 0.6,
        min_solid_fraction: 0.4,
    };

    /// Checks every parameter.
    pub fn validate(&self) -> Result<()> {
        check_param("static_friction", self.static_friction, 0.0, f64::INFINITY, Bounds::OpenHigh, "")?;
        check_param(
            "limit_friction",
            self.limit_friction,
            self.static_friction,
            f64::INFINITY,
            Bounds::OpenHigh,
            "",
        )?;
        check_param(
            "reference_inertial_number",
            self.reference_inertial_number,
            0.0,
            f64::INFINITY,
            Bounds::Open,
            "",
        )?;
        check_max_solid_fraction(self.max_solid_fraction)?;
        check_param(
            "min_solid_fraction",
            self.min_solid_fraction,
            0.0,
            self.max_solid_fraction,
            Bounds::Open,
            "",
        )
    }

    /// μ(I) (Jop et al. 2006, Eq. 2).
    pub fn friction<D: Scalar>(&self, inertial_number: D) -> D {
        (inertial_number.recip() * self.reference_inertial_number + 1.0).recip()
            * (self.limit_friction - self.static_friction)
            + self.static_friction
    }

    /// Inertial number I_θ of steady flow on a slope θ: μ(I_θ) = tan θ, i.e.
    /// I_θ = I_0 (tan θ − μ_s)/(μ_2 − tan θ); `None` outside μ_s < tan θ < μ_2 (no steady flow).
    pub fn inertial_number_for_friction(&self, friction: f64) -> Option<f64> {
        (friction > self.static_friction && friction < self.limit_friction).then(|| {
            self.reference_inertial_number * (friction - self.static_friction)
                / (self.limit_friction - friction)
        })
    }

    /// Inertial number of the dilatancy law at solid fraction v_s.
    pub fn inertial_number_for_solid_fraction<D: Scalar>(&self, v: D) -> D {
        (-v + self.max_solid_fraction) / (self.max_solid_fraction - self.min_solid_fraction)
    }

    /// Solid fraction of the dilatancy law at inertial number I.
    pub fn solid_fraction_for_inertial_number<D: Scalar>(&self, inertial_number: D) -> D {
        -(inertial_number * (self.max_solid_fraction - self.min_solid_fraction)) + self.max_solid_fraction
    }

    /// State at void ratio e, shear velocity γ̇d (m/s) and particle density ρ (kg/m³). Valid for
    /// φ_min ≤ v_s < φ_max (0 < I ≤ 1), i.e. e in ((1 − φ_max)/φ_max, (1 − φ_min)/φ_min].
    pub fn state<D: Scalar>(
        &self,
        void_ratio_e: D,
        shear_velocity: D,
        density: f64,
    ) -> Result<ModelState<D>> {
        self.validate()?;
        let (lo, hi) = (void_ratio(self.max_solid_fraction), void_ratio(self.min_solid_fraction));
        check_state("void_ratio", void_ratio_e.re(), lo, hi, Bounds::OpenLow, "")?;
        check_flow_inputs(shear_velocity, density)?;
        let (e, gd) = (void_ratio_e.re(), shear_velocity.re());
        let i = self.inertial_number_for_solid_fraction(solid_fraction(void_ratio_e));
        let ratio = shear_velocity / i;
        let sigma_z = finite_positive("sigma_z", ratio * ratio * density, e, gd)?;
        let tau_xz = sigma_z * self.friction(i);
        Ok(ModelState {
            sigma_z,
            tau_xz,
            granular_temperature: None,
            frictional_normal_stress: None,
            collisional_normal_stress: None,
            frictional_shear_stress: None,
            collisional_shear_stress: None,
            coefficients: None,
            regime: Regime::from_inertial_number(i.re()),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jop_2006_constants_are_the_papers_angles() {
        // Jop, Forterre & Pouliquen (2006): μ_s = tan 20.9°, μ_2 = tan 32.76°.
        assert!((MuI::JOP_2006.static_friction - 20.9f64.to_radians().tan()).abs() < 1e-15);
        assert!((MuI::JOP_2006.limit_friction - 32.76f64.to_radians().tan()).abs() < 1e-15);
    }
}
