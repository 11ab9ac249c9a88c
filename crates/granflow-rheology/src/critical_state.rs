//! The critical state line and the collisional–intermediate boundary line of the extended
//! critical-state framework (thesis Ch. 5), and their least-squares fits to measured states.

use std::f64::consts::LN_10;

use serde::{Deserialize, Serialize};

use crate::Scalar;
use crate::error::{Bounds, Result, RheologyError, check_param, check_state};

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

/// One measured steady state used to fit a line of the framework: void ratio e, vertical stress
/// σz (Pa) and shear stress τxz (Pa) (e.g. a DEM plane-shear result at the critical state).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShearPoint {
    /// Void ratio e, dimensionless.
    pub void_ratio: f64,
    /// Vertical normal stress σz, Pa, > 0.
    pub sigma_z: f64,
    /// Shear stress τxz, Pa, ≥ 0 (ignored by [`Cibl::fit`]).
    pub tau_xz: f64,
}

/// A least-squares line e = a + b log10 σz and how well it fits.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LineFit {
    /// Intercept a: e at σz = 1 Pa.
    pub intercept: f64,
    /// Slope b, void ratio per decade of σz.
    pub slope: f64,
    /// Root-mean-square residual of e.
    pub rms_residual: f64,
    /// Number of points.
    pub points: usize,
}

/// The fit of a critical state line (Eq. 5.1, 6.3) to critical-state points.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CslFit {
    /// Γ, λ (from the e – log σz fit) and μcs (from the τ – σz fit).
    pub line: CriticalStateLine,
    /// The e – log10 σz line (intercept Γ, slope −λ).
    pub void_ratio_fit: LineFit,
    /// Root-mean-square residual of τxz/σz about μcs.
    pub rms_friction_residual: f64,
}

/// The fit of a CIBL (Eq. 5.3) to boundary points.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CiblFit {
    /// Ω and κ.
    pub line: Cibl,
    /// The e – log10 σz line (intercept Ω, slope κ).
    pub void_ratio_fit: LineFit,
}

/// Ordinary least squares of e on x = log10 σz (σz > 0 and e finite at every point, at least two
/// distinct σz).
fn fit_line(points: &[ShearPoint], what: &str) -> Result<LineFit> {
    check_state("points", points.len() as f64, 2.0, f64::INFINITY, Bounds::OpenHigh, "")?;
    for p in points {
        check_state("sigma_z", p.sigma_z, 0.0, f64::INFINITY, Bounds::Open, "Pa")?;
        check_state("void_ratio", p.void_ratio, f64::NEG_INFINITY, f64::INFINITY, Bounds::Open, "")?;
    }
    let n = points.len() as f64;
    let xs: Vec<f64> = points.iter().map(|p| p.sigma_z.log10()).collect();
    let x_mean = xs.iter().sum::<f64>() / n;
    let y_mean = points.iter().map(|p| p.void_ratio).sum::<f64>() / n;
    let sxx: f64 = xs.iter().map(|x| (x - x_mean).powi(2)).sum();
    let sxy: f64 = xs.iter().zip(points).map(|(x, p)| (x - x_mean) * (p.void_ratio - y_mean)).sum();
    if sxx <= 1e-24 * n {
        return Err(RheologyError::NoState {
            target: what.into(),
            reason: "every point has the same σz: the slope is undetermined".into(),
        });
    }
    let slope = sxy / sxx;
    let intercept = y_mean - slope * x_mean;
    let ss: f64 = xs.iter().zip(points).map(|(x, p)| (p.void_ratio - intercept - slope * x).powi(2)).sum();
    Ok(LineFit { intercept, slope, rms_residual: (ss / n).sqrt(), points: points.len() })
}

impl CriticalStateLine {
    /// Fits Γ and λ by least squares of e on log10 σz (Eq. 5.1, 6.3a) and μcs by least squares of
    /// τxz = μcs σz through the origin (Eq. 5.2, 6.3b), μcs = Σ σz τxz / Σ σz², to critical-state
    /// points (thesis Sec. 5.2.1 fits Γ = 0.85, λ = 0.027 this way).
    ///
    /// Errors: fewer than two points, σz ≤ 0, τxz < 0 or non-finite values (naming the quantity);
    /// [`RheologyError::NoState`] when all σz are equal or the fitted λ is not positive (e does
    /// not fall as σz rises: the points are not a critical state line).
    pub fn fit(points: &[ShearPoint]) -> Result<CslFit> {
        let what = "a critical state line through the given points";
        let f = fit_line(points, what)?;
        for p in points {
            check_state("tau_xz", p.tau_xz, 0.0, f64::INFINITY, Bounds::OpenHigh, "Pa")?;
        }
        let s2: f64 = points.iter().map(|p| p.sigma_z * p.sigma_z).sum();
        let st: f64 = points.iter().map(|p| p.sigma_z * p.tau_xz).sum();
        let friction = st / s2;
        let line = CriticalStateLine { gamma: f.intercept, lambda: -f.slope, friction };
        if line.lambda.is_nan() || line.lambda <= 0.0 {
            return Err(RheologyError::NoState {
                target: what.into(),
                reason: format!("the fitted λ = {} is not positive (e must fall as σz rises)", line.lambda),
            });
        }
        line.validate()?;
        let n = points.len() as f64;
        let rms_friction_residual =
            (points.iter().map(|p| (p.tau_xz / p.sigma_z - friction).powi(2)).sum::<f64>() / n).sqrt();
        Ok(CslFit { line, void_ratio_fit: f, rms_friction_residual })
    }
}

impl Cibl {
    /// Fits Ω and κ by least squares of e on log10 σz (Eq. 5.3) to points on the
    /// collisional–intermediate boundary (thesis Sec. 5.2.1: where kinetic theory starts to deviate
    /// from the DEM; Ω = 0.85, κ = 0.005 there). τxz is not used.
    ///
    /// Errors: fewer than two points, σz ≤ 0 or non-finite values (naming the quantity);
    /// [`RheologyError::NoState`] when all σz are equal.
    pub fn fit(points: &[ShearPoint]) -> Result<CiblFit> {
        let f = fit_line(points, "a collisional–intermediate boundary line through the given points")?;
        let line = Cibl { omega: f.intercept, kappa: f.slope };
        line.validate()?;
        Ok(CiblFit { line, void_ratio_fit: f })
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

    fn pt(void_ratio: f64, sigma_z: f64, tau_xz: f64) -> ShearPoint {
        ShearPoint { void_ratio, sigma_z, tau_xz }
    }

    #[test]
    fn csl_fit_of_a_hand_computed_example() {
        // x = log10 σz = 1, 2, 3; e = 0.80, 0.77, 0.75. By hand: slope Σ(x−x̄)(e−ē)/Σ(x−x̄)² =
        // (−0.026667 − 0.023333)/2 = −0.025, Γ = ē + 0.025·2 = 0.823333…, residuals (1/600)·(1, −2, 1),
        // rms = √(6/3)/600 = 2.357e-3. μcs = Σστ/Σσ² with τ = 0.3σ, 0.4σ, 0.3σ:
        // (0.3·100 + 0.4·10⁴ + 0.3·10⁶)/(100 + 10⁴ + 10⁶) = 304030/1010100 = 0.300990…
        let f =
            CriticalStateLine::fit(&[pt(0.80, 10.0, 3.0), pt(0.77, 100.0, 40.0), pt(0.75, 1000.0, 300.0)])
                .expect("fit");
        assert_relative_eq!(f.line.lambda, 0.025, max_relative = 1e-12);
        assert_relative_eq!(f.line.gamma, 0.823_333_333_333_333_3, max_relative = 1e-12);
        assert_relative_eq!(f.void_ratio_fit.rms_residual, 2f64.sqrt() / 600.0, max_relative = 1e-9);
        assert_relative_eq!(f.line.friction, 304_030.0 / 1_010_100.0, max_relative = 1e-12);
        assert_eq!(f.void_ratio_fit.points, 3);
    }

    #[test]
    fn fits_recover_exact_lines() {
        let pts: Vec<ShearPoint> = [30.0, 984.0, 2.49e4, 1.5e5, 6e5]
            .iter()
            .map(|&s| pt(CSL.critical_void_ratio(s).expect("e"), s, 0.34 * s))
            .collect();
        let f = CriticalStateLine::fit(&pts).expect("fit");
        assert_relative_eq!(f.line.gamma, 0.85, max_relative = 1e-12);
        assert_relative_eq!(f.line.lambda, 0.027, max_relative = 1e-12);
        assert_relative_eq!(f.line.friction, 0.34, max_relative = 1e-12);
        assert!(f.void_ratio_fit.rms_residual < 1e-13 && f.rms_friction_residual < 1e-13);
        let thesis = Cibl { omega: 0.85, kappa: 0.005 };
        let pts: Vec<ShearPoint> =
            [1e2, 1e3, 1e5].iter().map(|&s| pt(thesis.void_ratio(s).expect("e"), s, 0.0)).collect();
        let c = Cibl::fit(&pts).expect("fit");
        assert_relative_eq!(c.line.omega, 0.85, max_relative = 1e-12);
        assert_relative_eq!(c.line.kappa, 0.005, max_relative = 1e-10);
    }

    #[test]
    fn bad_fit_input_is_named() {
        let one = [pt(0.8, 10.0, 3.0)];
        assert!(CriticalStateLine::fit(&one).unwrap_err().to_string().contains("points"));
        let flat = [pt(0.8, 10.0, 3.0), pt(0.7, 10.0, 3.0)];
        assert!(matches!(CriticalStateLine::fit(&flat), Err(RheologyError::NoState { .. })));
        let rising = [pt(0.7, 10.0, 3.0), pt(0.8, 100.0, 30.0)];
        assert!(CriticalStateLine::fit(&rising).unwrap_err().to_string().contains("λ"));
        let negative = [pt(0.8, -10.0, 3.0), pt(0.7, 100.0, 30.0)];
        assert!(Cibl::fit(&negative).unwrap_err().to_string().contains("sigma_z"));
        let tau = [pt(0.8, 10.0, -3.0), pt(0.7, 100.0, 30.0)];
        assert!(CriticalStateLine::fit(&tau).unwrap_err().to_string().contains("tau_xz"));
    }

    #[test]
    fn validation() {
        assert!(CriticalStateLine { lambda: 0.0, ..CSL }.validate().is_err());
        assert!(CriticalStateLine { friction: -0.1, ..CSL }.validate().is_err());
        assert!(CSL.validate().is_ok());
    }
}
