//! Kinetic theory of Lun et al. (1984) as written in the thesis, Eq. 6.2a–n.
//!
//! Source: C. K. K. Lun, S. B. Savage, D. J. Jeffrey, N. Chepurniy (1984), *Kinetic theories for
//! granular flow: inelastic particles in Couette flow and slightly inelastic particles in a
//! general flowfield*, J. Fluid Mech. 140:223–256, in the two-dimensional steady form of Ahn
//! (1989) quoted by the thesis (Sec. 6.2.1), with the radial distribution function of Johnson &
//! Jackson (1987), Eq. 6.2f.
//!
//! Every function is generic over a dual-number type, so one implementation gives values and
//! exact derivatives (`num-dual`). The only derivative that appears inside a definition,
//! ∂(v_s² g0)/∂v_s in g4 (Eq. 6.2k), is itself taken by automatic differentiation.
//!
//! Caveat: the thesis's MATLAB listing (App. B) prints 4/25 in g2; Eq. 6.2d, the listing's own
//! derivative `dg2` and Lun et al. (1984) have 64/25, which is used here (docs/thesis-conventions.md,
//! "The 64/25 of g2").

use std::f64::consts::PI;

use num_dual::Dual;
use serde::{Deserialize, Serialize};

use crate::Scalar;
use crate::error::{Bounds, Result, check_max_solid_fraction, check_param, check_state};

/// Densest packing of equal spheres, π/(3√2) ≈ 0.7405: the upper bound of v_s^m.
pub const DENSEST_PACKING: f64 = 0.740_480_489_693_061;

/// Parameters of the kinetic-theory closure.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KineticParams {
    /// Maximum (close-packing) solid volume fraction v_s^m, dimensionless, in (0, 0.7405].
    pub max_solid_fraction: f64,
    /// Normal restitution coefficient ε of particle–particle collisions, dimensionless, in (0, 1].
    pub restitution: f64,
}

impl KineticParams {
    /// Checks v_s^m ∈ (0, π/(3√2)] and ε ∈ (0, 1].
    pub fn validate(&self) -> Result<()> {
        check_max_solid_fraction(self.max_solid_fraction)?;
        check_param("restitution", self.restitution, 0.0, 1.0, Bounds::OpenLow, "")
    }

    /// η = (1 + ε)/2 (Eq. 6.2e).
    pub fn eta(&self) -> f64 {
        0.5 * (1.0 + self.restitution)
    }

    /// Minimum (close-packing) void ratio e^m = (1 − v_s^m)/v_s^m.
    pub fn min_void_ratio(&self) -> f64 {
        void_ratio(self.max_solid_fraction)
    }

    /// Checks that a void ratio is a valid state: finite and e > e^m (v_s < v_s^m, where g0 of
    /// Eq. 6.2f is positive; docs/thesis-conventions.md, "Void ratios at or below e_m").
    pub fn check_void_ratio(&self, e: f64) -> Result<()> {
        check_state("void_ratio", e, self.min_void_ratio(), f64::INFINITY, Bounds::Open, "")
    }

    /// Radial distribution function at contact g0 (Eq. 6.2f).
    pub fn g0<D: Scalar>(&self, v: D) -> D {
        g0(v, self.max_solid_fraction)
    }

    /// g1(v_s, ε) = v_s + 4 η v_s² g0: normal stress σ^{k/c} = ρ g1 T (Eq. 6.2a, 6.2c).
    pub fn g1<D: Scalar>(&self, v: D) -> D {
        let eta = self.eta();
        v + v * v * self.g0(v) * (4.0 * eta)
    }

    /// g2(v_s, ε): shear stress τ^{k/c} = ρ g2 γ̇d √T (Eq. 6.2b, 6.2d, with 64/25).
    pub fn g2<D: Scalar>(&self, v: D) -> D {
        let eta = self.eta();
        let g0 = self.g0(v);
        let a = 1.0 / (eta * (2.0 - eta));
        let b = 8.0 / 5.0 * (3.0 * eta - 1.0) / (2.0 - eta);
        let c = 64.0 / 25.0 * eta * ((3.0 * eta - 2.0) / (2.0 - eta) + 12.0 / PI);
        (g0.recip() * a + v * b + v * v * g0 * c) * (5.0 * PI.sqrt() / 96.0)
    }

    /// g3(v_s, ε): conductivity of fluctuation energy, q_s = −ρ d (g3 √T ∂T/∂z + g4 T^{3/2} ∂v_s/∂z)
    /// (Eq. 6.2h, 6.2j).
    pub fn g3<D: Scalar>(&self, v: D) -> D {
        let eta = self.eta();
        let g0 = self.g0(v);
        let pre = 25.0 * PI.sqrt() / (16.0 * eta * (41.0 - 33.0 * eta));
        let b = 12.0 / 5.0 * eta * (1.0 + eta * (4.0 * eta - 3.0));
        let c = 16.0 / 25.0 * eta * eta * (9.0 * eta * (4.0 * eta - 3.0) + 4.0 / PI * (41.0 - 33.0 * eta));
        (g0.recip() + v * b + v * v * g0 * c) * pre
    }

    /// g4(v_s, ε): flux of fluctuation energy driven by the solid-fraction gradient (Eq. 6.2k).
    /// The factor ∂(v_s² g0)/∂v_s is evaluated by automatic differentiation.
    pub fn g4<D: Scalar>(&self, v: D) -> D {
        let eta = self.eta();
        let pre = 15.0 * PI.sqrt() / 4.0 * (2.0 * eta - 1.0) * (eta - 1.0) / (41.0 - 33.0 * eta);
        let x = Dual::new(v, D::one());
        let d_v2g0 = (x * x * g0(x, self.max_solid_fraction)).eps;
        ((v * self.g0(v)).recip() + 12.0 / 5.0 * eta) * d_v2g0 * pre
    }

    /// g5(v_s, ε): collisional dissipation Υ = (ρ/d) g5 T^{3/2} (Eq. 6.2i, 6.2l).
    pub fn g5<D: Scalar>(&self, v: D) -> D {
        let eta = self.eta();
        v * v * self.g0(v) * (48.0 / PI.sqrt() * eta * (1.0 - eta))
    }

    /// Granular temperature of homogeneous steady simple shear with no conduction,
    /// T = (g2/g5)(γ̇d)² (Eq. 6.2n), in m²/s². Infinite for ε = 1 (no dissipation).
    pub fn homogeneous_temperature<D: Scalar>(&self, v: D, shear_velocity: D) -> D {
        self.g2(v) / self.g5(v) * shear_velocity * shear_velocity
    }
}

/// Radial distribution function at contact of Johnson & Jackson (1987),
/// g0 = 1/(1 − (v_s/v_s^m)^{1/3}) (thesis Eq. 6.2f).
pub fn g0<D: Scalar>(v: D, max_solid_fraction: f64) -> D {
    (-(v / max_solid_fraction).cbrt() + 1.0).recip()
}

/// Solid volume fraction v_s = 1/(1 + e) (thesis Eq. 6.10b).
pub fn solid_fraction<D: Scalar>(void_ratio: D) -> D {
    (void_ratio + 1.0).recip()
}

/// Void ratio e = (1 − v_s)/v_s (thesis Sec. 6.2.1).
pub fn void_ratio<D: Scalar>(solid_fraction: D) -> D {
    solid_fraction.recip() - 1.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use num_dual::{Dual64, DualStruct};

    const KT: KineticParams = KineticParams { max_solid_fraction: 0.61, restitution: 0.81 };

    /// Central finite difference of a scalar function.
    fn fd(f: impl Fn(f64) -> f64, x: f64) -> f64 {
        let h = 1e-6 * x.abs().max(1e-3);
        (f(x + h) - f(x - h)) / (2.0 * h)
    }

    #[test]
    fn dual_derivatives_match_finite_differences() {
        for &v in &[0.2, 0.4, 0.5, 0.55, 0.6] {
            let d = |f: &dyn Fn(Dual64) -> Dual64| f(Dual64::from_re(v).derivative()).eps;
            let checks: [(&str, f64, f64); 6] = [
                ("g0", d(&|x| KT.g0(x)), fd(|x| KT.g0(x), v)),
                ("g1", d(&|x| KT.g1(x)), fd(|x| KT.g1(x), v)),
                ("g2", d(&|x| KT.g2(x)), fd(|x| KT.g2(x), v)),
                ("g3", d(&|x| KT.g3(x)), fd(|x| KT.g3(x), v)),
                ("g4", d(&|x| KT.g4(x)), fd(|x| KT.g4(x), v)),
                ("g5", d(&|x| KT.g5(x)), fd(|x| KT.g5(x), v)),
            ];
            for (name, ad, fdv) in checks {
                // Central differences with h = 1e-6 v are accurate to ~1e-8 relative here.
                assert_relative_eq!(ad, fdv, max_relative = 1e-6, epsilon = 1e-9);
                assert!(ad.is_finite(), "{name}");
            }
        }
    }

    #[test]
    fn g4_derivative_factor_matches_closed_form() {
        // ∂(v² g0)/∂v = 2 v g0 + v² g0² (v/vm)^{-2/3} / (3 vm), written out only to check the AD.
        let v: f64 = 0.5;
        let vm = KT.max_solid_fraction;
        let g0v = KT.g0(v);
        let closed = 2.0 * v * g0v + v * v * g0v * g0v * (v / vm).powf(-2.0 / 3.0) / (3.0 * vm);
        let eta = KT.eta();
        let pre = 15.0 * PI.sqrt() / 4.0 * (2.0 * eta - 1.0) * (eta - 1.0) / (41.0 - 33.0 * eta);
        let expected = (1.0 / (v * g0v) + 12.0 / 5.0 * eta) * closed * pre;
        assert_relative_eq!(KT.g4(v), expected, max_relative = 1e-14);
    }

    #[test]
    fn dilute_limits_of_lun_et_al() {
        // As v_s → 0: g0 → 1, g1 → v_s, g2 → 5√π/(96 η(2−η)), g5 ∝ v_s² (Lun et al. 1984).
        let v = 1e-9;
        assert_relative_eq!(KT.g0(v), 1.0, max_relative = 1e-2);
        assert_relative_eq!(KT.g1(v), v, max_relative = 1e-6);
        let eta = KT.eta();
        assert_relative_eq!(KT.g2(v), 5.0 * PI.sqrt() / (96.0 * eta * (2.0 - eta)), max_relative = 1e-2);
        // Elastic particles do not dissipate: g5 = 0 at ε = 1; g4 vanishes too (factor η − 1).
        let elastic = KineticParams { max_solid_fraction: 0.61, restitution: 1.0 };
        assert_eq!(elastic.g5(0.5), 0.0);
        assert_eq!(elastic.g4(0.5), 0.0);
    }

    #[test]
    fn g5_equals_mfix_form() {
        // Eq. 6.2l: 48/√π η(1−η) v² g0 = 12/√π (1−ε²) v² g0, the MFIX form of Lun et al.'s
        // dissipation (docs/thesis-conventions.md, "g5 in the MFIX form").
        let v: f64 = 0.45;
        let eps = KT.restitution;
        let mfix = 12.0 / PI.sqrt() * (1.0 - eps * eps) * v * v * KT.g0(v);
        assert_relative_eq!(KT.g5(v), mfix, max_relative = 1e-14);
    }

    #[test]
    fn validation_names_the_parameter() {
        let bad = KineticParams { max_solid_fraction: 0.61, restitution: 1.5 };
        let msg = bad.validate().unwrap_err().to_string();
        assert!(msg.contains("restitution") && msg.contains("(0, 1]"), "{msg}");
        let bad = KineticParams { max_solid_fraction: 0.8, restitution: 0.5 };
        assert!(bad.validate().unwrap_err().to_string().contains("max_solid_fraction"));
        assert!(KT.check_void_ratio(KT.min_void_ratio()).is_err());
        assert!(KT.check_void_ratio(0.7).is_ok());
        assert!(KT.check_void_ratio(f64::NAN).is_err());
        let _ = KT.g0(Dual64::from(0.3)).re();
    }
}
