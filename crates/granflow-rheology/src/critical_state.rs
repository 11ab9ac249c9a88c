//! The critical state line and the collisional–intermediate boundary line of the extended
//! critical-state framework (thesis Ch. 5).

use std::f64::consts::LN_10;

use serde::{Deserialize, Serialize};

use crate::Scalar;
use crate::error::{Bounds, Result, check_param, check_state};

/// Critical state line in the e – log σz plane with Coulomb friction: e_cs = Γ − λ log10 σz^f
/// (thesis Eq. 5.1, 6.3a) and τ^f = μ_cs σz^f (Eq. 6.3b).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CriticalStateLine {
    /// Γ: critical-state void ratio at σz^f = 1 Pa, dimensionless, finite.
    pub gamma: f64,
    /// λ: slope of the line, void ratio per decade of stress, dimensionless, > 0.
    pub lambda: f64,
    /// μ_cs = tan φ_cs: critical-state (bulk) friction coefficient, dimensionless, ≥ 0.
    pub friction: f64,
}

impl CriticalStateLine {
    /// Checks Γ finite, λ > 0, μ_cs ≥ 0.
    pub fn validate(&self) -> Result<()> {
        check_param("critical_state.gamma", self.gamma, f64::NEG_INFINITY, f64::INFINITY, Bounds::Open, "")?;
        check_param("critical_state.lambda", self.lambda, 0.0, f64::INFINITY, Bounds::Open, "")?;
        check_param("critical_state.friction", self.friction, 0.0, f64::INFINITY, Bounds::OpenHigh, "")
    }

    /// Frictional vertical normal stress at void ratio e, σz^f(e) = 10^{(Γ − e)/λ} in Pa
    /// (thesis Eq. 6.7c, the CSL of Eq. 6.3a solved for the stress).
    pub fn frictional_normal_stress<D: Scalar>(&self, e: D) -> D {
        ((-e + self.gamma) * (LN_10 / self.lambda)).exp()
    }

    /// Frictional shear stress τ^f(e) = μ_cs σz^f(e) in Pa (thesis Eq. 6.3b, 6.7f).
    pub fn frictional_shear_stress<D: Scalar>(&self, e: D) -> D {
        self.frictional_normal_stress(e) * self.friction
    }

    /// Critical-state void ratio at a frictional normal stress σz^f > 0 Pa (thesis Eq. 5.1, 6.3a).
    pub fn critical_void_ratio(&self, frictional_normal_stress: f64) -> Result<f64> {
        check_state(
            "frictional_normal_stress",
            frictional_normal_stress,
            0.0,
            f64::INFINITY,
            Bounds::Open,
            "Pa",
        )?;
        Ok(self.gamma - self.lambda * frictional_normal_stress.log10())
    }
}

/// Collisional–intermediate boundary line e = Ω + κ log10 σz (thesis Eq. 5.3, Sec. 5.2.1): states
/// above it (larger e at the same σz) are collisional.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cibl {
    /// Ω: void ratio of the line at σz = 1 Pa, dimensionless, finite.
    pub omega: f64,
    /// κ: slope, void ratio per decade of stress, dimensionless, finite (positive in the thesis).
    pub kappa: f64,
}

impl Cibl {
    /// Checks Ω and κ finite.
    pub fn validate(&self) -> Result<()> {
        check_param("cibl.omega", self.omega, f64::NEG_INFINITY, f64::INFINITY, Bounds::Open, "")?;
        check_param("cibl.kappa", self.kappa, f64::NEG_INFINITY, f64::INFINITY, Bounds::Open, "")
    }

    /// Void ratio of the boundary at vertical stress σz > 0 Pa (Eq. 5.3).
    pub fn void_ratio(&self, sigma_z: f64) -> Result<f64> {
        check_state("sigma_z", sigma_z, 0.0, f64::INFINITY, Bounds::Open, "Pa")?;
        Ok(self.omega + self.kappa * sigma_z.log10())
    }

    /// Whether a state (e, σz) lies on the collisional side of the boundary (e ≥ e_CIBL(σz)).
    pub fn is_collisional(&self, void_ratio: f64, sigma_z: f64) -> Result<bool> {
        Ok(void_ratio >= self.void_ratio(sigma_z)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    const CSL: CriticalStateLine = CriticalStateLine { gamma: 0.85, lambda: 0.027, friction: 0.34 };

    #[test]
    fn csl_inverts() {
        for &s in &[1.0, 984.0, 2.49e4, 1e5] {
            let e = CSL.critical_void_ratio(s).unwrap();
            assert_relative_eq!(CSL.frictional_normal_stress(e), s, max_relative = 1e-12);
        }
        // σz^f = 1 Pa at e = Γ by definition of Γ.
        assert_relative_eq!(CSL.frictional_normal_stress(0.85), 1.0, max_relative = 1e-15);
        assert_relative_eq!(CSL.frictional_shear_stress(0.85), 0.34, max_relative = 1e-15);
        assert!(CSL.critical_void_ratio(0.0).is_err());
    }

    #[test]
    fn cibl_of_the_thesis() {
        // Sec. 5.2.1: Ω = 0.85, κ = 0.005; at σz = 10 kPa the boundary is at e = 0.87.
        let c = Cibl { omega: 0.85, kappa: 0.005 };
        assert_relative_eq!(c.void_ratio(1e4).unwrap(), 0.87, max_relative = 1e-14);
        assert!(c.is_collisional(0.9, 1e4).unwrap());
        assert!(!c.is_collisional(0.8, 1e4).unwrap());
    }

    #[test]
    fn validation() {
        assert!(CriticalStateLine { lambda: 0.0, ..CSL }.validate().is_err());
        assert!(CriticalStateLine { friction: -0.1, ..CSL }.validate().is_err());
        assert!(CSL.validate().is_ok());
    }
}
