//! Louge (2003) model as evaluated in the thesis (Sec. 6.2.3, Eq. 6.5): additive stresses as in
//! Savage (1982), but the shear work of *both* frictional and collisional stresses produces
//! fluctuation energy.
//!
//! Source: M. Y. Louge (2003), *Model for dense granular flows down bumpy inclines*, Phys. Rev. E
//! 67:061303; the thesis replaces Louge's Jenkins (1993) collisional stresses by Lun et al.
//! (1984) (Eq. 6.2a–b) and his frictional stresses by the CSL (Eq. 6.3), and so does this code.
//!
//! The homogeneous energy balance (Eq. 6.5b) ρ g2 √T (γ̇d)² + μ_cs σz^f γ̇d − ρ g5 T^{3/2} = 0 is a
//! cubic a s³ + b s + c = 0 in s = √T with a = ρ g5 > 0, b = −ρ g2 (γ̇d)² < 0, c = −μ_cs σz^f γ̇d ≤ 0:
//! one sign change, so exactly one positive root (Descartes), found by Newton from above and
//! differentiated implicitly (num-dual) so that T carries exact derivatives.

use num_dual::{Dual, implicit_derivative};
use serde::{Deserialize, Serialize};

use super::{assemble_state, check_flow_inputs, finite};
use crate::Scalar;
use crate::critical_state::CriticalStateLine;
use crate::error::{Result, RheologyError};
use crate::kinetic::{KineticParams, solid_fraction};
use crate::state::ModelState;

/// Parameters of the Louge (2003) model (the thesis uses Table 6.1).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Louge2003 {
    /// Kinetic-theory parameters v_s^m and ε.
    pub kinetic: KineticParams,
    /// Critical state line Γ, λ and μ_cs of the frictional part.
    pub critical_state: CriticalStateLine,
}

/// Residual of Eq. 6.5b divided by ρ, in s = √T: g5 s³ − g2 (γ̇d)² s − (μ_cs σz^f/ρ) γ̇d.
fn energy_residual<T: Scalar>(s: T, g2: T, g5: T, gd: T, friction_source: T) -> T {
    g5 * s * s * s - g2 * gd * gd * s - friction_source * gd
}

impl Louge2003 {
    /// Checks every parameter.
    pub fn validate(&self) -> Result<()> {
        self.kinetic.validate()?;
        self.critical_state.validate()
    }

    /// Granular temperature T (m²/s²): the unique positive root of Eq. 6.5b.
    pub fn temperature<D: Scalar>(&self, void_ratio: D, shear_velocity: D, density: f64) -> Result<D> {
        let kt = &self.kinetic;
        let v = solid_fraction(void_ratio);
        let g2 = kt.g2(v);
        let g5 = kt.g5(v);
        let src = self.critical_state.frictional_shear_stress(void_ratio) / density;
        let (a, b, c) = (g5.re(), -(g2 * shear_velocity * shear_velocity).re(), -(src * shear_velocity).re());
        let (e, gd) = (void_ratio.re(), shear_velocity.re());
        if a.is_nan() || a <= 0.0 {
            // ε = 1: no collisional dissipation, no steady temperature.
            return Err(RheologyError::NoState {
                target: format!("a steady granular temperature at e = {e}, γ̇d = {gd} m/s"),
                reason: "g5 = 0 (restitution ε = 1): nothing dissipates the fluctuation energy".into(),
            });
        }
        // Start above the root: s0 = √(−b/a) + ∛(−c/a) gives f(s0) ≥ 0, and f is convex and
        // increasing there, so Newton decreases monotonically onto the root.
        let mut s = (-b / a).sqrt() + (-c / a).cbrt();
        for _ in 0..100 {
            let f = a * s * s * s + b * s + c;
            let df = 3.0 * a * s * s + b;
            let step = f / df;
            s -= step;
            if step.abs() <= 4.0 * f64::EPSILON * s.abs() {
                break;
            }
        }
        let s = finite("granular_temperature", s, e, gd)?;
        let root = implicit_derivative::<_, D, [Dual<D>; 4]>(
            |s, p: &[Dual<D>; 4]| energy_residual(s, p[0], p[1], p[2], p[3]),
            s,
            &[g2, g5, shear_velocity, src],
        );
        Ok(root * root)
    }

    /// State at void ratio e, shear velocity γ̇d (m/s) and particle density ρ (kg/m³): stresses as
    /// in Savage (1982) (Eq. 6.1–6.3) with T from Eq. 6.5b.
    pub fn state<D: Scalar>(&self, void_ratio: D, shear_velocity: D, density: f64) -> Result<ModelState<D>> {
        self.validate()?;
        self.kinetic.check_void_ratio(void_ratio.re())?;
        check_flow_inputs(shear_velocity, density)?;
        let t = self.temperature(void_ratio, shear_velocity, density)?;
        assemble_state(&self.kinetic, &self.critical_state, void_ratio, shear_velocity, density, t, None)
    }
}
