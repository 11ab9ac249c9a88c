//! The output of every model: a homogeneous steady simple-shear state, its parts, and the
//! dimensionless groups and flow regime derived from it.

use serde::{Deserialize, Serialize};

use crate::Scalar;

/// Flow regime of a state.
///
/// The rule (documented in `docs/models.md`): for models that split the normal stress into a
/// rate-independent frictional part and a rate-dependent kinetic/collisional part, the regime
/// follows the collisional share s = σz^{k/c}/σz of the vertical stress:
/// quasi-static if s < [`QUASI_STATIC_MAX_SHARE`] (the stress is rate-independent to 1 %),
/// collisional if s > [`COLLISIONAL_MIN_SHARE`] (frictional contacts carry under 1 %), intermediate
/// otherwise. For the stress-coefficient model s = 1 exactly when e ≥ e* (F1 = 1, thesis Sec. 6.3).
/// Models without that split (μ(I)) use the inertial-number ranges of GDR MiDi (2004):
/// I < 10⁻³ quasi-static, I > 10⁻¹ collisional.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Regime {
    /// Rate-independent frictional flow (on the critical state line).
    QuasiStatic,
    /// Frictional and collisional mechanisms together.
    Intermediate,
    /// Rate-dependent collisional flow (above the CIBL).
    Collisional,
}

impl Regime {
    /// Kebab-case name used in CSV and JSON output.
    pub fn as_str(&self) -> &'static str {
        match self {
            Regime::QuasiStatic => "quasi-static",
            Regime::Intermediate => "intermediate",
            Regime::Collisional => "collisional",
        }
    }

    /// Regime from the collisional share s = σz^{k/c}/σz of the vertical stress.
    pub fn from_collisional_share(share: f64) -> Self {
        if share < QUASI_STATIC_MAX_SHARE {
            Regime::QuasiStatic
        } else if share > COLLISIONAL_MIN_SHARE {
            Regime::Collisional
        } else {
            Regime::Intermediate
        }
    }

    /// Regime from the inertial number (GDR MiDi 2004, Eur. Phys. J. E 14:341, Sec. 3).
    pub fn from_inertial_number(inertial_number: f64) -> Self {
        if inertial_number < 1e-3 {
            Regime::QuasiStatic
        } else if inertial_number > 1e-1 {
            Regime::Collisional
        } else {
            Regime::Intermediate
        }
    }
}

impl std::fmt::Display for Regime {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Below this collisional share of σz a state is quasi-static.
pub const QUASI_STATIC_MAX_SHARE: f64 = 0.01;
/// Above this collisional share of σz a state is collisional.
pub const COLLISIONAL_MIN_SHARE: f64 = 0.99;

/// The stress coefficients of the thesis's model (Eq. 6.9) and the unknowns they come from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StressCoefficients<D> {
    /// β1: kinetic/collisional shear stress coefficient (Eq. 6.15), ≥ 1.
    pub beta1: D,
    /// β2: frictional stress coefficient (Eq. 6.9e), ≥ 0.
    pub beta2: D,
    /// β3: kinetic/collisional normal stress coefficient (Eq. 6.17).
    pub beta3: D,
    /// F1: volume fraction of colliding particles (root of Eq. 6.16), in (0, 1].
    pub collisional_fraction: D,
    /// e_cs: void ratio of the particle clusters (Eq. 6.12b). When e ≥ e* there are no clusters
    /// and Eq. 6.12b gives its bound e*.
    pub critical_void_ratio: D,
}

impl<D: Scalar> StressCoefficients<D> {
    /// Real parts.
    pub fn re(&self) -> StressCoefficients<f64> {
        StressCoefficients {
            beta1: self.beta1.re(),
            beta2: self.beta2.re(),
            beta3: self.beta3.re(),
            collisional_fraction: self.collisional_fraction.re(),
            critical_void_ratio: self.critical_void_ratio.re(),
        }
    }
}

/// A homogeneous steady simple-shear state of a model at (e, γ̇d).
///
/// Stresses are in Pa, the granular temperature in m²/s². The parts add up:
/// σz = `frictional_normal_stress` + `collisional_normal_stress` and
/// τxz = `frictional_shear_stress` + `collisional_shear_stress` wherever the parts are defined. For the
/// stress-coefficient model the parts are the *modified* ones of Eq. 6.9 (β2σz^f, β3σz^{k/c},
/// β2τ^f, β1τ^{k/c}).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModelState<D> {
    /// Total vertical normal stress σz, Pa.
    pub sigma_z: D,
    /// Total shear stress τxz, Pa.
    pub tau_xz: D,
    /// Translational granular temperature T, m²/s² (`None` for models without it, μ(I)).
    pub granular_temperature: Option<D>,
    /// Rate-independent (frictional) part of σz, Pa (`None` where the model does not split σz).
    pub frictional_normal_stress: Option<D>,
    /// Rate-dependent (kinetic/collisional) part of σz, Pa (`None` where the model does not split σz).
    pub collisional_normal_stress: Option<D>,
    /// Frictional part of τxz, Pa (`None` where the model does not split τxz).
    pub frictional_shear_stress: Option<D>,
    /// Kinetic/collisional part of τxz, Pa (`None` where the model does not split τxz).
    pub collisional_shear_stress: Option<D>,
    /// Stress coefficients (stress-coefficient model only).
    pub coefficients: Option<StressCoefficients<D>>,
    /// Flow regime (see [`Regime`] for the rule).
    pub regime: Regime,
}

impl<D: Scalar> ModelState<D> {
    /// Bulk friction coefficient μ = τxz/σz.
    pub fn friction_coefficient(&self) -> D {
        self.tau_xz / self.sigma_z
    }

    /// Collisional share s = σz^{k/c}/σz of the vertical stress, in [0, 1] (`None` where the model
    /// does not split σz).
    pub fn collisional_share(&self) -> Option<D> {
        self.collisional_normal_stress.map(|c| c / self.sigma_z)
    }

    /// Real parts of every field.
    pub fn re(&self) -> ModelState<f64> {
        ModelState {
            sigma_z: self.sigma_z.re(),
            tau_xz: self.tau_xz.re(),
            granular_temperature: self.granular_temperature.map(|t| t.re()),
            frictional_normal_stress: self.frictional_normal_stress.map(|t| t.re()),
            collisional_normal_stress: self.collisional_normal_stress.map(|t| t.re()),
            frictional_shear_stress: self.frictional_shear_stress.map(|t| t.re()),
            collisional_shear_stress: self.collisional_shear_stress.map(|t| t.re()),
            coefficients: self.coefficients.map(|c| c.re()),
            regime: self.regime,
        }
    }
}

/// A remark on a valid state that the equations allow but that a user should see.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StateFlag {
    /// The cluster void ratio e_cs of Eq. 6.12b is below the minimum void ratio e^m: the text of
    /// Sec. 6.3.2 states e^m ≤ e_cs ≤ e*, but Eq. 6.12b enforces only e_cs ≤ e*
    /// (docs/thesis-conventions.md, "Cluster void ratio below e_m").
    /// The state is reported as computed, with this flag, not hidden or clipped.
    ClusterVoidRatioBelowMinimum {
        /// e_cs of the state.
        critical_void_ratio: f64,
        /// e^m = (1 − v_s^m)/v_s^m of the model.
        min_void_ratio: f64,
    },
}

impl std::fmt::Display for StateFlag {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StateFlag::ClusterVoidRatioBelowMinimum { critical_void_ratio, min_void_ratio } => write!(
                f,
                "e_cs = {critical_void_ratio:.6} < e_m = {min_void_ratio:.6}: Eq. 6.12b does not enforce \
                 e_m <= e_cs (thesis Sec. 6.3.2)"
            ),
        }
    }
}

/// Inertial number I = γ̇d √(ρ/σz) (da Cruz et al. 2005; thesis Sec. 5.2.2).
pub fn inertial_number<D: Scalar>(shear_velocity: D, density: f64, sigma_z: D) -> D {
    shear_velocity * (sigma_z.recip() * density).sqrt()
}

/// Savage number Sa = ρ d² γ̇²/σz = ρ (γ̇d)²/σz (thesis Eq. 3.8).
pub fn savage_number<D: Scalar>(shear_velocity: D, density: f64, sigma_z: D) -> D {
    shear_velocity * shear_velocity * density / sigma_z
}

/// Inverse Savage number Sa⁻¹ = σz/(ρ (γ̇d)²) (thesis Tables 3.3, 4.1).
pub fn inverse_savage_number<D: Scalar>(shear_velocity: D, density: f64, sigma_z: D) -> D {
    savage_number(shear_velocity, density, sigma_z).recip()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn dimensionless_groups_of_table_4_1() {
        // Table 4.1 case C: σz = 984 Pa, ρ = 1095 kg/m³, γ̇d = 0.381 m/s → Sa⁻¹ = 6.19 (printed 6.175,
        // from the unrounded γ̇ = 9.537 s⁻¹ and d = 0.04 m: γ̇d = 0.38148 m/s).
        let gd = 9.537 * 0.04;
        assert_relative_eq!(inverse_savage_number(gd, 1095.0, 984.0), 6.175, max_relative = 1e-3);
        assert_relative_eq!(inertial_number(gd, 1095.0, 984.0), 1.0 / 6.175f64.sqrt(), max_relative = 1e-3);
    }

    #[test]
    fn regime_thresholds() {
        assert_eq!(Regime::from_collisional_share(0.0), Regime::QuasiStatic);
        assert_eq!(Regime::from_collisional_share(0.5), Regime::Intermediate);
        assert_eq!(Regime::from_collisional_share(1.0), Regime::Collisional);
        assert_eq!(Regime::from_inertial_number(1e-4), Regime::QuasiStatic);
        assert_eq!(Regime::from_inertial_number(0.5), Regime::Collisional);
        assert_eq!(Regime::Collisional.to_string(), "collisional");
    }
}
