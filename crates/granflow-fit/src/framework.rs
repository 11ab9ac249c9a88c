//! The extended critical-state framework of thesis Ch. 5 fitted to DEM steady states.
//!
//! From a table of steady shear states ([`DemPoint`]) [`fit_framework`] derives:
//!
//! 1. **Shear-velocity groups** ([`ShearVelocityGroup`]): points whose characteristic shear
//!    velocity γ̇d agrees within a relative tolerance form one supercritical state line (thesis
//!    Sec. 5.2.1, Fig. 5.2a: one line per γ̇d).
//! 2. **The kinetic-theory comparison** of every point ([`KineticComparison`]): the vertical stress
//!    of Lun et al. (1984) kinetic theory for homogeneous steady simple shear at the point's
//!    (e, γ̇d, ρ), σz^KT = ρ g1 T with T = (g2/g5)(γ̇d)² (thesis Eq. 6.2a, 6.2n), against the
//!    measured σz. The point *departs* from kinetic theory when
//!    |log10(σz/σz^KT)| > max(log10(1 + tol), 3 s), s the standard error of the log ratio
//!    propagated from the point's `_err` columns (see [`KineticComparison`]).
//! 3. **The regime of every point** ([`Regime`]), by the rule of [`classify`]:
//!    quasi-static if the inertial number I = γ̇d √(ρ/σz) is below I_qs (da Cruz et al. 2005,
//!    the variable of thesis Sec. 5.2.2 and Fig. 5.5; default 10⁻³), otherwise collisional if
//!    kinetic theory describes the point (no departure: thesis Sec. 5.2.1, "the collisional regimes
//!    [are predicted] using the kinetic theory"), otherwise intermediate.
//! 4. **The critical state line** ([`CslEstimate`]): Γ, λ of e = Γ − λ log10 σz (thesis Eq. 5.1,
//!    6.3a) and μcs of τxz = μcs σz (Eq. 5.2, 6.3b) fitted to the quasi-static points.
//! 5. **The supercritical state lines**: e = a + b log10 σz fitted to each group's intermediate and
//!    collisional points (Sec. 5.2.1; the thesis notes they are two curves meeting near the CIBL,
//!    so the straight line is a summary, its χ² says how good).
//! 6. **The collisional–intermediate boundary line** ([`CiblEstimate`]): Ω, κ of
//!    e = Ω + κ log10 σz (Eq. 5.3) fitted to one *boundary point* per group, the state at which
//!    kinetic theory starts to depart from the group's points (Sec. 5.2.1, Fig. 5.2b; see
//!    [`BoundaryPoint`] for the precise rule).
//!
//! Every parameter comes with its standard error (see [`StateLine`] for the method). Parts that
//! cannot be fitted (too few points of a kind) are reported as [`Part::NotFitted`] with the reason;
//! [`Part::require`] turns that into a [`FitError`] naming what is missing. No I/O here.

use std::f64::consts::LN_10;

use granflow_rheology::kinetic::solid_fraction;
use granflow_rheology::{KineticParams, Regime, Scalar};
use num_dual::Dual64;
use serde::Serialize;

use crate::points::{DemPoint, FitError};

/// Default I_qs: states with inertial number I < 10⁻³ are quasi-static (da Cruz et al. 2005,
/// Phys. Rev. E 72:021309; GDR MiDi 2004, Eur. Phys. J. E 14:341 — the variable I of thesis
/// Sec. 5.2.2).
pub const DEFAULT_QUASI_STATIC_INERTIAL_NUMBER: f64 = 1e-3;

/// Default relative tolerance of the kinetic-theory test: a point agrees with kinetic theory when
/// σz and σz^KT differ by less than a factor 1.2 (see [`FrameworkOptions::kinetic_tolerance`]).
pub const DEFAULT_KINETIC_TOLERANCE: f64 = 0.2;

/// Default relative tolerance of the shear-velocity groups (5 %).
pub const DEFAULT_GROUP_TOLERANCE: f64 = 0.05;

/// Smallest ratio σz,max/σz,min a line in the e – log σz plane is fitted over: points whose σz
/// agree within 5 % are one prescribed stress (the servo holds σz within 1.5 % and the measured
/// stresses agree with it within 3–5 %, thesis Sec. 3.2.3), so they fix no slope.
pub const MIN_STRESS_RATIO_SPAN: f64 = 1.05;

/// Kinetic-theory parameters of thesis Fig. 5.2(b) and Table 6.1: v_s^m = 0.61, ε = 0.81
/// (fitted to the DEM; the DEM particles had ε = 0.75).
pub const THESIS_KINETIC: KineticParams = KineticParams { max_solid_fraction: 0.61, restitution: 0.81 };

/// Choices of the fit.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FrameworkOptions {
    /// I_qs: a state with inertial number I = γ̇d √(ρ/σz) below it is quasi-static (> 0).
    pub quasi_static_inertial_number: f64,
    /// Kinetic theory of the departure test (Lun et al. 1984; thesis Eq. 6.2).
    pub kinetic: KineticParams,
    /// tol: the point agrees with kinetic theory when 1/(1 + tol) ≤ σz/σz^KT ≤ 1 + tol (and within
    /// three standard errors); > 0. The thesis reads the departure off a log plot (Fig. 5.2b);
    /// the default 20 % is four times the scatter of its stress measurements (Sec. 3.2.3).
    pub kinetic_tolerance: f64,
    /// Relative tolerance of the shear-velocity groups: a point joins a group when its γ̇d exceeds
    /// the group's smallest by at most this fraction (≥ 0).
    pub group_tolerance: f64,
}

impl Default for FrameworkOptions {
    fn default() -> Self {
        Self {
            quasi_static_inertial_number: DEFAULT_QUASI_STATIC_INERTIAL_NUMBER,
            kinetic: THESIS_KINETIC,
            kinetic_tolerance: DEFAULT_KINETIC_TOLERANCE,
            group_tolerance: DEFAULT_GROUP_TOLERANCE,
        }
    }
}

impl FrameworkOptions {
    /// Checks every option, naming the bad one.
    pub fn validate(&self) -> Result<(), FitError> {
        let range = |field: &str, value: f64, ok: bool, expected: &str| {
            if ok {
                Ok(())
            } else {
                Err(FitError::OutOfRange { field: field.into(), value, expected: expected.into() })
            }
        };
        let i = self.quasi_static_inertial_number;
        range("quasi_static_inertial_number", i, i.is_finite() && i > 0.0, "(0, ∞)")?;
        let t = self.kinetic_tolerance;
        range("kinetic_tolerance", t, t.is_finite() && t > 0.0, "(0, ∞)")?;
        let g = self.group_tolerance;
        range("group_tolerance", g, g.is_finite() && g >= 0.0, "[0, ∞)")?;
        self.kinetic.validate()?;
        let eps = self.kinetic.restitution;
        range("kinetic.restitution", eps, eps < 1.0, "(0, 1) (ε = 1 gives no steady temperature, Eq. 6.2n)")
    }

    /// The regime criterion in words (written beside the results).
    pub fn criterion(&self) -> String {
        format!(
            "quasi-static if I = γ̇d·sqrt(ρ/σz) < {} (da Cruz et al. 2005; thesis Sec. 5.2.2); otherwise \
             collisional if Lun et al. (1984) kinetic theory (v_s^m = {}, ε = {}; thesis Eq. 6.2a, 6.2n) \
             gives σz within a factor {} of the measured σz and within 3 standard errors (thesis \
             Sec. 5.2.1), intermediate if not",
            self.quasi_static_inertial_number,
            self.kinetic.max_solid_fraction,
            self.kinetic.restitution,
            1.0 + self.kinetic_tolerance
        )
    }
}

/// How a standard error was estimated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ErrorMethod {
    /// Ordinary least squares; the covariance is s²(XᵀX)⁻¹ with s² the residual variance
    /// (n − p degrees of freedom). Used when some point of the fit has no `_err`.
    OrdinaryLeastSquares,
    /// Weighted least squares with weights 1/σᵢ² from the points' `_err` (effective variance
    /// σᵢ² = σ_y² + b² σ_x², Orear 1982, Am. J. Phys. 50:912); the covariance is (XᵀWX)⁻¹ scaled
    /// by max(1, χ²/ν), so it is never smaller than the propagated errors and grows when the
    /// points scatter more than their errors say.
    WeightedLeastSquares,
}

/// A straight line e = intercept + slope·log10(σz/Pa) fitted in the e – log σz plane, with
/// standard errors.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct StateLine {
    /// Void ratio at σz = 1 Pa.
    pub intercept: f64,
    /// Standard error of the intercept.
    pub intercept_err: f64,
    /// Void ratio per decade of σz.
    pub slope: f64,
    /// Standard error of the slope.
    pub slope_err: f64,
    /// Covariance of intercept and slope.
    pub covariance: f64,
    /// Number of points.
    pub points: usize,
    /// How the errors were estimated.
    pub method: ErrorMethod,
    /// χ²/ν of a weighted fit with ν = n − 2 > 0 (`None` for OLS or ν = 0).
    pub chi2_reduced: Option<f64>,
    /// Root-mean-square residual of e.
    pub rms_residual: f64,
    /// Smallest and largest σz of the points, Pa.
    pub sigma_z_range: (f64, f64),
}

impl StateLine {
    /// e of the line at σz (Pa).
    pub fn void_ratio(&self, sigma_z: f64) -> f64 {
        self.intercept + self.slope * sigma_z.log10()
    }
}

/// One point of a line fit in the e – log σz plane: x = log10 σz, y = e, their standard errors
/// where known, and an interval along which the point is only known to lie somewhere (uniformly).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LineDatum {
    /// x = log10(σz/Pa).
    pub x: f64,
    /// y = e.
    pub y: f64,
    /// Standard error of x, if known.
    pub x_err: Option<f64>,
    /// Standard error of y, if known.
    pub y_err: Option<f64>,
    /// (Δx, Δy): the point lies uniformly on the segment of this length and direction centred on
    /// (x, y) (zero for a measured point; the bracket of a [`BoundaryPoint`]).
    pub interval: (f64, f64),
}

impl LineDatum {
    /// A measured point, no interval.
    pub fn measured(x: f64, y: f64, x_err: Option<f64>, y_err: Option<f64>) -> Self {
        Self { x, y, x_err, y_err, interval: (0.0, 0.0) }
    }

    /// Whether the point carries its own uncertainty: y_err > 0 or a nonzero interval.
    fn has_error(&self) -> bool {
        self.y_err.is_some_and(|e| e > 0.0) || self.interval != (0.0, 0.0)
    }

    /// Variance of the residual y − a − b x for slope b: σ_y² + b² σ_x² (effective variance) plus
    /// (Δy − b Δx)²/12 from the uniform interval; `None` where it is not positive.
    fn residual_variance(&self, slope: f64) -> Option<f64> {
        let (dx, dy) = self.interval;
        let sy = self.y_err.unwrap_or(0.0);
        let sx = self.x_err.unwrap_or(0.0);
        let v = sy * sy + (slope * sx).powi(2) + (dy - slope * dx).powi(2) / 12.0;
        (v > 0.0).then_some(v)
    }
}

/// Fits e = a + b log10 σz to `data` (`what` names the line in errors).
///
/// Weighted least squares (see [`ErrorMethod::WeightedLeastSquares`]; the weights depend on b,
/// so the fit is iterated to convergence from the OLS slope) when every point has a positive
/// residual variance, ordinary least squares otherwise. Needs ≥ 2 points when weighted, ≥ 3 when
/// not (the residual variance needs a degree of freedom), and σz spanning a factor
/// [`MIN_STRESS_RATIO_SPAN`].
pub fn fit_state_line(data: &[LineDatum], what: &str) -> Result<StateLine, FitError> {
    let not_enough = |reason: String| FitError::NotEnoughPoints { what: what.into(), reason };
    for d in data {
        let errs = [d.x_err, d.y_err].into_iter().flatten();
        let all = [d.x, d.y, d.interval.0, d.interval.1].into_iter().chain(errs);
        if let Some(v) = all.clone().find(|v| !v.is_finite()) {
            return Err(FitError::OutOfRange {
                field: format!("{what}: a point"),
                value: v,
                expected: "finite".into(),
            });
        }
    }
    let n = data.len();
    let ols_slope = || -> Option<(f64, f64)> {
        let nf = n as f64;
        let xm = data.iter().map(|d| d.x).sum::<f64>() / nf;
        let ym = data.iter().map(|d| d.y).sum::<f64>() / nf;
        let sxx: f64 = data.iter().map(|d| (d.x - xm).powi(2)).sum();
        let sxy: f64 = data.iter().map(|d| (d.x - xm) * (d.y - ym)).sum();
        (sxx > 0.0).then(|| (sxy / sxx, ym - sxy / sxx * xm))
    };
    let weighted = n > 0 && data.iter().all(LineDatum::has_error);
    let min_points = if weighted { 2 } else { 3 };
    if n < min_points {
        return Err(not_enough(format!(
            "{n} point(s), at least {min_points} needed ({})",
            if weighted {
                "every point has an error"
            } else {
                "without `_err` the error needs a residual degree of freedom"
            }
        )));
    }
    let (x_lo, x_hi) =
        data.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), d| (a.min(d.x), b.max(d.x)));
    if x_hi - x_lo < MIN_STRESS_RATIO_SPAN.log10() {
        return Err(not_enough(format!(
            "σz spans only {:.4} to {:.4} Pa (a factor {:.4}); a slope needs a factor of at least {MIN_STRESS_RATIO_SPAN}",
            10f64.powf(x_lo),
            10f64.powf(x_hi),
            10f64.powf(x_hi - x_lo)
        )));
    }
    let sigma_z_range = (10f64.powf(x_lo), 10f64.powf(x_hi));
    let Some((mut b, mut a)) = ols_slope() else {
        return Err(not_enough("every point has the same σz".into()));
    };
    let rms =
        |a: f64, b: f64| (data.iter().map(|d| (d.y - a - b * d.x).powi(2)).sum::<f64>() / n as f64).sqrt();
    if !weighted {
        let nf = n as f64;
        let xm = data.iter().map(|d| d.x).sum::<f64>() / nf;
        let sxx: f64 = data.iter().map(|d| (d.x - xm).powi(2)).sum();
        let rss: f64 = data.iter().map(|d| (d.y - a - b * d.x).powi(2)).sum();
        let s2 = rss / (nf - 2.0);
        return Ok(StateLine {
            intercept: a,
            intercept_err: (s2 * (1.0 / nf + xm * xm / sxx)).sqrt(),
            slope: b,
            slope_err: (s2 / sxx).sqrt(),
            covariance: -xm * s2 / sxx,
            points: n,
            method: ErrorMethod::OrdinaryLeastSquares,
            chi2_reduced: None,
            rms_residual: rms(a, b),
            sigma_z_range,
        });
    }
    let mut sums = (0.0, 0.0, 0.0);
    for _ in 0..50 {
        let (mut s, mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for d in data {
            let w = 1.0 / d.residual_variance(b).unwrap_or(f64::INFINITY);
            s += w;
            sx += w * d.x;
            sy += w * d.y;
            sxx += w * d.x * d.x;
            sxy += w * d.x * d.y;
        }
        let det = s * sxx - sx * sx;
        if !(det > 0.0 && det.is_finite()) {
            return Err(not_enough("the weighted normal equations are singular".into()));
        }
        let b_new = (s * sxy - sx * sy) / det;
        a = (sxx * sy - sx * sxy) / det;
        sums = (s, sx, sxx);
        let done = (b_new - b).abs() <= 1e-12 * (1.0 + b.abs());
        b = b_new;
        if done {
            break;
        }
    }
    let (s, sx, sxx) = sums;
    let det = s * sxx - sx * sx;
    let chi2: f64 = data
        .iter()
        .map(|d| (d.y - a - b * d.x).powi(2) / d.residual_variance(b).unwrap_or(f64::INFINITY))
        .sum();
    let dof = n - 2;
    let chi2_reduced = (dof > 0).then(|| chi2 / dof as f64);
    let scale = chi2_reduced.map_or(1.0, |c| c.max(1.0));
    Ok(StateLine {
        intercept: a,
        intercept_err: (scale * sxx / det).sqrt(),
        slope: b,
        slope_err: (scale * s / det).sqrt(),
        covariance: -scale * sx / det,
        points: n,
        method: ErrorMethod::WeightedLeastSquares,
        chi2_reduced,
        rms_residual: rms(a, b),
        sigma_z_range,
    })
}

/// A friction coefficient μ of τxz = μ σz (a line through the origin of the τ – σz plane) with
/// its standard error.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FrictionFit {
    /// μ.
    pub mu: f64,
    /// Standard error of μ.
    pub mu_err: f64,
    /// Number of points.
    pub points: usize,
    /// How the error was estimated: weighted with σᵢ² = τ_err² + μ² σz_err² when every point has
    /// `tau_xz_err`, else weighted by σz⁻² (a common relative error of τxz, so μ is the mean of
    /// τxz/σz and its error the standard error of that mean).
    pub method: ErrorMethod,
    /// χ²/ν of the weighted fit (ν = n − 1 > 0).
    pub chi2_reduced: Option<f64>,
    /// Root-mean-square residual of τxz/σz about μ.
    pub rms_residual: f64,
}

/// Fits τxz = μ σz through the origin (thesis Eq. 5.2, 6.3b) to `points`.
///
/// Without `tau_xz_err` on every point the fit weights each point by σz⁻² (DEM stress
/// fluctuations scale with the stress; an unweighted fit through the origin would be set by the
/// largest σz alone); that is the mean of τxz/σz, with the standard error s/√n of the mean
/// (≥ 2 points). With errors it is weighted least squares (≥ 1 point), error scaled by
/// max(1, χ²/ν) as in [`ErrorMethod::WeightedLeastSquares`].
pub fn fit_friction(points: &[&DemPoint], what: &str) -> Result<FrictionFit, FitError> {
    let n = points.len();
    let ratios: Vec<f64> = points.iter().map(|p| p.friction()).collect();
    let mean = ratios.iter().sum::<f64>() / n.max(1) as f64;
    let rms = |mu: f64| (ratios.iter().map(|r| (r - mu).powi(2)).sum::<f64>() / n.max(1) as f64).sqrt();
    let weighted = n > 0 && points.iter().all(|p| p.tau_xz.err.is_some_and(|e| e > 0.0));
    if !weighted {
        if n < 2 {
            return Err(FitError::NotEnoughPoints {
                what: what.into(),
                reason: format!("{n} point(s) without `tau_xz_err`; at least 2 needed"),
            });
        }
        let s2 = ratios.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        return Ok(FrictionFit {
            mu: mean,
            mu_err: (s2 / n as f64).sqrt(),
            points: n,
            method: ErrorMethod::OrdinaryLeastSquares,
            chi2_reduced: None,
            rms_residual: rms(mean),
        });
    }
    let var = |p: &DemPoint, mu: f64| {
        let st = p.tau_xz.err.unwrap_or(0.0);
        let ss = p.sigma_z.err.unwrap_or(0.0);
        st * st + mu * mu * ss * ss
    };
    let mut mu = mean;
    let mut swxx = 0.0;
    for _ in 0..50 {
        let (mut sxy, mut sxx) = (0.0, 0.0);
        for p in points {
            let w = 1.0 / var(p, mu);
            sxy += w * p.sigma_z.value * p.tau_xz.value;
            sxx += w * p.sigma_z.value * p.sigma_z.value;
        }
        let new = sxy / sxx;
        swxx = sxx;
        let done = (new - mu).abs() <= 1e-13 * (1.0 + mu.abs());
        mu = new;
        if done {
            break;
        }
    }
    let chi2: f64 = points.iter().map(|p| (p.tau_xz.value - mu * p.sigma_z.value).powi(2) / var(p, mu)).sum();
    let chi2_reduced = (n > 1).then(|| chi2 / (n - 1) as f64);
    let scale = chi2_reduced.map_or(1.0, |c| c.max(1.0));
    Ok(FrictionFit {
        mu,
        mu_err: (scale / swxx).sqrt(),
        points: n,
        method: ErrorMethod::WeightedLeastSquares,
        chi2_reduced,
        rms_residual: rms(mu),
    })
}

/// The critical state line fitted to the quasi-static points: e_cs = Γ − λ log10 σz (thesis
/// Eq. 5.1, 6.3a) and τxz = μcs σz (Eq. 5.2, 6.3b), with standard errors.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CslEstimate {
    /// Γ: critical-state void ratio at σz = 1 Pa.
    pub gamma: f64,
    /// Standard error of Γ.
    pub gamma_err: f64,
    /// λ: void ratio lost per decade of σz (> 0).
    pub lambda: f64,
    /// Standard error of λ.
    pub lambda_err: f64,
    /// Covariance of Γ and λ (Γ at 1 Pa is far from the data: the two are strongly correlated).
    pub gamma_lambda_covariance: f64,
    /// μcs = tan φcs.
    pub mu_cs: f64,
    /// Standard error of μcs.
    pub mu_cs_err: f64,
    /// The e – log σz fit (intercept Γ, slope −λ).
    pub void_ratio_line: StateLine,
    /// The τ – σz fit.
    pub friction_line: FrictionFit,
    /// Whether λ > 0, as a model's CSL needs (Eq. 6.3a). A flat or rising fitted line is still
    /// reported, with its error, because it is a measurement: the quasi-static points' e does
    /// not fall with σz over their range.
    pub lambda_positive: bool,
}

impl CslEstimate {
    /// As the rheology crate's line (for model curves; meaningful only when `lambda_positive`).
    pub fn line(&self) -> granflow_rheology::CriticalStateLine {
        granflow_rheology::CriticalStateLine { gamma: self.gamma, lambda: self.lambda, friction: self.mu_cs }
    }
}

/// Fits the critical state line to (quasi-static) points; errors name what is missing.
pub fn fit_critical_state_line(points: &[&DemPoint]) -> Result<CslEstimate, FitError> {
    let what = "critical state line (quasi-static points)";
    let data: Vec<LineDatum> = points.iter().map(|p| line_datum(p)).collect();
    let line = fit_state_line(&data, what)?;
    if !line.slope.is_finite() {
        return Err(FitError::OutOfRange {
            field: format!("λ of the {what}"),
            value: -line.slope,
            expected: "finite".into(),
        });
    }
    let friction_line = fit_friction(points, what)?;
    Ok(CslEstimate {
        gamma: line.intercept,
        gamma_err: line.intercept_err,
        lambda: -line.slope,
        lambda_err: line.slope_err,
        gamma_lambda_covariance: -line.covariance,
        mu_cs: friction_line.mu,
        mu_cs_err: friction_line.mu_err,
        lambda_positive: line.slope < 0.0,
        void_ratio_line: line,
        friction_line,
    })
}

/// (log10 σz, e) of a point with the errors of its `_err` columns.
fn line_datum(p: &DemPoint) -> LineDatum {
    let s = p.sigma_z.value;
    LineDatum::measured(
        s.log10(),
        p.void_ratio.value,
        p.sigma_z.err.map(|e| e / (s * LN_10)),
        p.void_ratio.err,
    )
}

/// Vertical stress of Lun et al. (1984) kinetic theory in homogeneous steady simple shear,
/// σz^KT = ρ g1(v_s) T with T = (g2/g5)(γ̇d)² and v_s = 1/(1 + e) (thesis Eq. 6.2a, 6.2n, 6.10b), Pa.
pub fn kinetic_normal_stress<D: Scalar>(
    kinetic: &KineticParams,
    void_ratio: D,
    shear_velocity: f64,
    density: f64,
) -> D {
    let v = solid_fraction(void_ratio);
    kinetic.g1(v) * kinetic.homogeneous_temperature(v, D::from(shear_velocity)) * density
}

/// Shear stress of Lun et al. (1984) kinetic theory in homogeneous steady simple shear,
/// τxz^KT = ρ g2 γ̇d √T with T = (g2/g5)(γ̇d)² (thesis Eq. 6.2b, 6.2n), Pa.
pub fn kinetic_shear_stress(
    kinetic: &KineticParams,
    void_ratio: f64,
    shear_velocity: f64,
    density: f64,
) -> f64 {
    let v = solid_fraction(void_ratio);
    density * kinetic.g2(v) * shear_velocity * kinetic.homogeneous_temperature(v, shear_velocity).sqrt()
}

/// A point against kinetic theory (thesis Sec. 5.2.1: the KTGF lines of Fig. 5.2b against the DEM).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct KineticComparison {
    /// σz^KT at the point's (e, γ̇d, ρ) (see [`kinetic_normal_stress`]), Pa; `None` where kinetic
    /// theory has no state (e ≤ e_m or γ̇d = 0).
    pub sigma_z_kinetic: Option<f64>,
    /// δ = log10(σz/σz^KT).
    pub log_ratio: Option<f64>,
    /// Standard error s of δ: s² = (σz_err/(σz ln 10))² + (∂log10σz^KT/∂e · e_err)²
    /// + (2 γ̇d_err/(γ̇d ln 10))² (∂/∂e exact, by dual numbers); 0 without `_err` columns.
    pub log_ratio_err: f64,
    /// The departure threshold max(log10(1 + tol), 3 s).
    pub threshold: f64,
    /// |δ| > threshold, or kinetic theory has no state here.
    pub departs: bool,
}

impl KineticComparison {
    /// |δ| − threshold (> 0: departs); `None` where kinetic theory has no state.
    pub fn margin(&self) -> Option<f64> {
        self.log_ratio.map(|d| d.abs() - self.threshold)
    }
}

/// Compares a point with kinetic theory (see [`KineticComparison`]).
pub fn compare_with_kinetic_theory(p: &DemPoint, options: &FrameworkOptions) -> KineticComparison {
    let kt = &options.kinetic;
    let base = log10_1p(options.kinetic_tolerance);
    let (e, gd) = (p.void_ratio.value, p.shear_velocity.value);
    if kt.check_void_ratio(e).is_err() || gd.is_nan() || gd <= 0.0 {
        return KineticComparison {
            sigma_z_kinetic: None,
            log_ratio: None,
            log_ratio_err: 0.0,
            threshold: base,
            departs: true,
        };
    }
    let s = kinetic_normal_stress(kt, Dual64::from_re(e).derivative(), gd, p.density);
    let sigma_kt = s.re;
    let dlog_de = s.eps / (sigma_kt * LN_10);
    let log_ratio = (p.sigma_z.value / sigma_kt).log10();
    let var = p.sigma_z.err.map_or(0.0, |e| (e / (p.sigma_z.value * LN_10)).powi(2))
        + p.void_ratio.err.map_or(0.0, |e| (dlog_de * e).powi(2))
        + p.shear_velocity.err.map_or(0.0, |e| (2.0 * e / (gd * LN_10)).powi(2));
    let err = var.sqrt();
    let threshold = base.max(3.0 * err);
    let valid = sigma_kt.is_finite() && sigma_kt > 0.0 && log_ratio.is_finite();
    KineticComparison {
        sigma_z_kinetic: valid.then_some(sigma_kt),
        log_ratio: valid.then_some(log_ratio),
        log_ratio_err: err,
        threshold,
        departs: !valid || log_ratio.abs() > threshold,
    }
}

fn log10_1p(x: f64) -> f64 {
    x.ln_1p() / LN_10
}

/// The regime rule of this fit (module docs, item 3): I < I_qs → quasi-static; else no
/// departure from kinetic theory → collisional; else intermediate.
pub fn classify(inertial_number: f64, kinetic: &KineticComparison, options: &FrameworkOptions) -> Regime {
    if inertial_number < options.quasi_static_inertial_number {
        Regime::QuasiStatic
    } else if !kinetic.departs {
        Regime::Collisional
    } else {
        Regime::Intermediate
    }
}

/// One point with what the fit derived for it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClassifiedPoint {
    /// Row name of the point.
    pub name: String,
    /// Its regime.
    pub regime: Regime,
    /// Index of its shear-velocity group in [`FrameworkFit::groups`].
    pub group: usize,
    /// Inertial number I = γ̇d √(ρ/σz) (da Cruz et al. 2005; thesis Sec. 5.2.2).
    pub inertial_number: f64,
    /// Inverse Savage number σz/(ρ(γ̇d)²) (thesis Eq. 3.8).
    pub inverse_savage_number: f64,
    /// μ = τxz/σz.
    pub friction: f64,
    /// The kinetic-theory comparison.
    pub kinetic: KineticComparison,
    /// Whether the point entered the fits (`false` for points whose drift test found no steady
    /// state: they are classified and drawn but not fitted).
    pub used: bool,
}

/// A fit that may not have been possible.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Part<T> {
    /// The fit.
    Fitted(T),
    /// Why there is none (names the missing points).
    NotFitted(String),
}

impl<T> Part<T> {
    /// The fit, if any.
    pub fn fitted(&self) -> Option<&T> {
        match self {
            Part::Fitted(t) => Some(t),
            Part::NotFitted(_) => None,
        }
    }

    /// The fit, or a [`FitError::NotEnoughPoints`] naming `what` and why.
    pub fn require(&self, what: &str) -> Result<&T, FitError> {
        match self {
            Part::Fitted(t) => Ok(t),
            Part::NotFitted(reason) => {
                Err(FitError::NotEnoughPoints { what: what.into(), reason: reason.clone() })
            }
        }
    }

    fn from_result(r: Result<T, FitError>) -> Self {
        match r {
            Ok(t) => Part::Fitted(t),
            Err(FitError::NotEnoughPoints { reason, .. }) => Part::NotFitted(reason),
            Err(e) => Part::NotFitted(e.to_string()),
        }
    }
}

/// Points of (nearly) one characteristic shear velocity: one supercritical state line
/// (thesis Sec. 5.2.1, Fig. 5.2a).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ShearVelocityGroup {
    /// Mean γ̇d of the group's points, m/s.
    pub shear_velocity: f64,
    /// Smallest and largest γ̇d of the group, m/s.
    pub shear_velocity_range: (f64, f64),
    /// Mean particle density of the group's points, kg/m³ (for its kinetic-theory line).
    pub density: f64,
    /// Indices of its points in [`FrameworkFit::points`], in the table's order.
    pub points: Vec<usize>,
    /// The supercritical state line e = a + b log10 σz through its intermediate and collisional
    /// points.
    pub line: Part<StateLine>,
    /// The group has no used intermediate or collisional point (its points lie on the CSL): it
    /// has no supercritical line, and that is not counted as a missing part.
    pub quasi_static_only: bool,
}

/// The state of one group at which kinetic theory starts to depart from the DEM (thesis
/// Sec. 5.2.1): a point of the CIBL.
///
/// Rule: the group's used points sorted by e, descending (from the collisional end); the first
/// pair (upper, lower) of neighbours where the upper agrees with kinetic theory and the lower
/// departs. The boundary lies on the segment between them, where the margin |δ| − threshold of
/// [`KineticComparison`] interpolated linearly in e crosses zero (the midpoint when the lower point
/// has no kinetic-theory state). Its uncertainty: the departure is only known to start within
/// the bracket, so the point is taken uniform over the segment (standard error |Δ|/√12 along it,
/// [`LineDatum::interval`]), plus the interpolated measurement errors.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct BoundaryPoint {
    /// Group index.
    pub group: usize,
    /// Void ratio e of the boundary.
    pub void_ratio: f64,
    /// Vertical stress σz of the boundary, Pa.
    pub sigma_z: f64,
    /// Index of the last point that agrees with kinetic theory.
    pub upper: usize,
    /// Index of the first point that departs.
    pub lower: usize,
    /// Position t ∈ [0, 1] of the boundary between them (0 at the upper point).
    pub fraction: f64,
}

/// The CIBL e = Ω + κ log10 σz (thesis Eq. 5.3) fitted to the boundary points, with errors.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CiblEstimate {
    /// Ω: void ratio of the boundary at σz = 1 Pa.
    pub omega: f64,
    /// Standard error of Ω.
    pub omega_err: f64,
    /// κ: slope per decade of σz.
    pub kappa: f64,
    /// Standard error of κ.
    pub kappa_err: f64,
    /// Covariance of Ω and κ.
    pub omega_kappa_covariance: f64,
    /// The fit.
    pub line: StateLine,
}

impl CiblEstimate {
    /// As the rheology crate's line.
    pub fn line(&self) -> granflow_rheology::Cibl {
        granflow_rheology::Cibl { omega: self.omega, kappa: self.kappa }
    }
}

/// How many points of each kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Counts {
    /// All points.
    pub points: usize,
    /// Points used in the fits (steady states).
    pub used: usize,
    /// Used quasi-static points (the CSL's).
    pub quasi_static: usize,
    /// Used intermediate points.
    pub intermediate: usize,
    /// Used collisional points.
    pub collisional: usize,
    /// Shear-velocity groups.
    pub groups: usize,
    /// Groups with a fitted supercritical state line.
    pub supercritical_lines: usize,
    /// Boundary points (groups whose points cross from agreeing with kinetic theory to departing).
    pub boundary_points: usize,
}

/// The extended critical-state framework fitted to DEM points.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FrameworkFit {
    /// The choices of the fit.
    pub options: FrameworkOptions,
    /// The regime criterion in words.
    pub criterion: String,
    /// Counts of points by kind.
    pub counts: Counts,
    /// Every point, in the table's order.
    pub points: Vec<ClassifiedPoint>,
    /// The shear-velocity groups, by increasing γ̇d.
    pub groups: Vec<ShearVelocityGroup>,
    /// The critical state line (from the quasi-static points).
    pub csl: Part<CslEstimate>,
    /// The CIBL's points, one per group at most.
    pub boundary_points: Vec<BoundaryPoint>,
    /// The CIBL.
    pub cibl: Part<CiblEstimate>,
}

impl FrameworkFit {
    /// Every part that could not be fitted: (name, reason).
    pub fn not_fitted(&self) -> Vec<(String, String)> {
        let mut out = Vec::new();
        if let Part::NotFitted(r) = &self.csl {
            out.push(("critical state line".to_string(), r.clone()));
        }
        for g in &self.groups {
            if let (Part::NotFitted(r), false) = (&g.line, g.quasi_static_only) {
                out.push((
                    format!("supercritical state line at γ̇d = {:.4} m/s", g.shear_velocity),
                    r.clone(),
                ));
            }
        }
        if let Part::NotFitted(r) = &self.cibl {
            out.push(("collisional–intermediate boundary line".to_string(), r.clone()));
        }
        out
    }
}

/// Checks one point's values, naming the point and the field.
fn check_point(p: &DemPoint) -> Result<(), FitError> {
    let bad = |field: &str, value: f64, expected: &str| FitError::OutOfRange {
        field: format!("point `{}`: {field}", p.name),
        value,
        expected: expected.into(),
    };
    let checks: [(&str, f64, bool, &str); 6] = [
        ("void_ratio", p.void_ratio.value, p.void_ratio.value > 0.0, "(0, ∞)"),
        ("sigma_z", p.sigma_z.value, p.sigma_z.value > 0.0, "(0, ∞) Pa"),
        ("tau_xz", p.tau_xz.value, p.tau_xz.value >= 0.0, "[0, ∞) Pa"),
        ("shear_velocity", p.shear_velocity.value, p.shear_velocity.value >= 0.0, "[0, ∞) m/s"),
        ("diameter", p.diameter, p.diameter > 0.0, "(0, ∞) m"),
        ("density", p.density, p.density > 0.0, "(0, ∞) kg/m³"),
    ];
    for (field, value, ok, expected) in checks {
        if !(ok && value.is_finite()) {
            return Err(bad(field, value, expected));
        }
    }
    let errs = [
        ("void_ratio_err", p.void_ratio.err),
        ("sigma_z_err", p.sigma_z.err),
        ("tau_xz_err", p.tau_xz.err),
        ("shear_velocity_err", p.shear_velocity.err),
    ];
    for (field, err) in errs {
        if let Some(e) = err
            && !(e >= 0.0 && e.is_finite())
        {
            return Err(bad(field, e, "[0, ∞)"));
        }
    }
    Ok(())
}

/// Groups point indices by γ̇d: sorted by γ̇d, a point joins the current group when
/// γ̇d ≤ (1 + tol)·γ̇d_min of the group (γ̇d = 0 only joins zeros). When every point has a
/// [`DemPoint::group_value`] (a chosen column, such as the prescribed wall velocity), points
/// with equal values form a group instead.
fn group_by_shear_velocity(points: &[DemPoint], tol: f64) -> Vec<Vec<usize>> {
    if !points.is_empty() && points.iter().all(|p| p.group_value.is_some()) {
        let mut values: Vec<f64> = points.iter().filter_map(|p| p.group_value).collect();
        values.sort_by(f64::total_cmp);
        values.dedup();
        return values
            .iter()
            .map(|v| (0..points.len()).filter(|&i| points[i].group_value == Some(*v)).collect())
            .collect();
    }
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.sort_by(|&a, &b| points[a].shear_velocity.value.total_cmp(&points[b].shear_velocity.value));
    let mut groups: Vec<Vec<usize>> = Vec::new();
    let mut first = f64::NAN;
    for i in order {
        let gd = points[i].shear_velocity.value;
        let joins = !groups.is_empty() && if first == 0.0 { gd == 0.0 } else { gd <= first * (1.0 + tol) };
        if joins {
            if let Some(g) = groups.last_mut() {
                g.push(i);
            }
        } else {
            groups.push(vec![i]);
            first = gd;
        }
    }
    for g in &mut groups {
        g.sort_unstable();
    }
    groups
}

/// The boundary point of one group (see [`BoundaryPoint`]), as a point and as a line datum.
fn boundary_of_group(
    group: usize,
    members: &[usize],
    points: &[DemPoint],
    classified: &[ClassifiedPoint],
) -> Option<(BoundaryPoint, LineDatum)> {
    let mut order: Vec<usize> = members.iter().copied().filter(|&i| classified[i].used).collect();
    order.sort_by(|&a, &b| points[b].void_ratio.value.total_cmp(&points[a].void_ratio.value));
    let pair =
        order.windows(2).find(|w| !classified[w[0]].kinetic.departs && classified[w[1]].kinetic.departs)?;
    let (u, l) = (pair[0], pair[1]);
    let mu = classified[u].kinetic.margin().unwrap_or(0.0).min(0.0);
    let t = match classified[l].kinetic.margin() {
        Some(ml) if ml - mu > 0.0 => (-mu / (ml - mu)).clamp(0.0, 1.0),
        _ => 0.5,
    };
    let (du, dl) = (line_datum(&points[u]), line_datum(&points[l]));
    let lerp = |a: f64, b: f64| a + t * (b - a);
    let lerp_err = |a: Option<f64>, b: Option<f64>| match (a, b) {
        (Some(a), Some(b)) => Some(((1.0 - t) * (1.0 - t) * a * a + t * t * b * b).sqrt()),
        _ => None,
    };
    let datum = LineDatum {
        x: lerp(du.x, dl.x),
        y: lerp(du.y, dl.y),
        x_err: lerp_err(du.x_err, dl.x_err),
        y_err: lerp_err(du.y_err, dl.y_err),
        interval: (dl.x - du.x, dl.y - du.y),
    };
    let bp = BoundaryPoint {
        group,
        void_ratio: datum.y,
        sigma_z: 10f64.powf(datum.x),
        upper: u,
        lower: l,
        fraction: t,
    };
    Some((bp, datum))
}

/// Fits the CIBL (Eq. 5.3) to boundary points given as line data (see [`BoundaryPoint`]).
pub fn fit_cibl(data: &[LineDatum]) -> Result<CiblEstimate, FitError> {
    let line =
        fit_state_line(data, "collisional–intermediate boundary line (one boundary point per γ̇d group)")?;
    Ok(CiblEstimate {
        omega: line.intercept,
        omega_err: line.intercept_err,
        kappa: line.slope,
        kappa_err: line.slope_err,
        omega_kappa_covariance: line.covariance,
        line,
    })
}

/// Fits the extended critical-state framework to `points` (see the module docs).
///
/// Errors: no points, a bad option or a bad point value (naming the point and the field). Parts
/// that cannot be fitted are [`Part::NotFitted`] with the reason.
pub fn fit_framework(points: &[DemPoint], options: &FrameworkOptions) -> Result<FrameworkFit, FitError> {
    options.validate()?;
    if points.is_empty() {
        return Err(FitError::NotEnoughPoints {
            what: "extended critical-state framework".into(),
            reason: "the table has no points".into(),
        });
    }
    for p in points {
        check_point(p)?;
    }
    let groups_idx = group_by_shear_velocity(points, options.group_tolerance);
    let mut group_of = vec![0; points.len()];
    for (g, members) in groups_idx.iter().enumerate() {
        for &i in members {
            group_of[i] = g;
        }
    }
    let classified: Vec<ClassifiedPoint> = points
        .iter()
        .zip(&group_of)
        .map(|(p, &group)| {
            let kinetic = compare_with_kinetic_theory(p, options);
            let inertial_number = p.inertial_number();
            ClassifiedPoint {
                name: p.name.clone(),
                regime: classify(inertial_number, &kinetic, options),
                group,
                inertial_number,
                inverse_savage_number: p.inverse_savage(),
                friction: p.friction(),
                kinetic,
                used: p.steady_state_found,
            }
        })
        .collect();
    let cl = &classified;
    let used = |r: Regime| (0..points.len()).filter(move |&i| cl[i].used && cl[i].regime == r);
    let quasi_static: Vec<&DemPoint> = used(Regime::QuasiStatic).map(|i| &points[i]).collect();
    let csl = Part::from_result(if quasi_static.is_empty() {
        Err(FitError::NotEnoughPoints {
            what: "critical state line".into(),
            reason: format!(
                "no quasi-static points (none with I < {}); the CSL needs at least 2 with `_err`, 3 without",
                options.quasi_static_inertial_number
            ),
        })
    } else {
        fit_critical_state_line(&quasi_static)
    });
    let mut groups = Vec::new();
    let mut boundary_points = Vec::new();
    let mut boundary_data = Vec::new();
    for (g, members) in groups_idx.iter().enumerate() {
        let gds: Vec<f64> = members.iter().map(|&i| points[i].shear_velocity.value).collect();
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let gd = mean(&gds);
        let what = format!("supercritical state line at γ̇d = {gd:.4} m/s");
        let data: Vec<LineDatum> = members
            .iter()
            .filter(|&&i| classified[i].used && classified[i].regime != Regime::QuasiStatic)
            .map(|&i| line_datum(&points[i]))
            .collect();
        let quasi_static_only = data.is_empty();
        let line = if quasi_static_only {
            Part::NotFitted("every point of the group is quasi-static (on the CSL)".into())
        } else {
            Part::from_result(fit_state_line(&data, &what))
        };
        if let Some((bp, datum)) = boundary_of_group(g, members, points, &classified) {
            boundary_points.push(bp);
            boundary_data.push(datum);
        }
        let densities: Vec<f64> = members.iter().map(|&i| points[i].density).collect();
        groups.push(ShearVelocityGroup {
            shear_velocity: gd,
            shear_velocity_range: (
                gds.iter().copied().fold(f64::INFINITY, f64::min),
                gds.iter().copied().fold(0.0, f64::max),
            ),
            density: mean(&densities),
            points: members.clone(),
            line,
            quasi_static_only,
        });
    }
    let cibl = Part::from_result(if boundary_data.is_empty() {
        Err(FitError::NotEnoughPoints {
            what: "collisional–intermediate boundary line".into(),
            reason: "no γ̇d group has a point that agrees with kinetic theory above one that departs from it"
                .into(),
        })
    } else {
        fit_cibl(&boundary_data)
    });
    let counts = Counts {
        points: points.len(),
        used: classified.iter().filter(|c| c.used).count(),
        quasi_static: used(Regime::QuasiStatic).count(),
        intermediate: used(Regime::Intermediate).count(),
        collisional: used(Regime::Collisional).count(),
        groups: groups.len(),
        supercritical_lines: groups.iter().filter(|g| g.line.fitted().is_some()).count(),
        boundary_points: boundary_points.len(),
    };
    Ok(FrameworkFit {
        options: *options,
        criterion: options.criterion(),
        counts,
        points: classified,
        groups,
        csl,
        boundary_points,
        cibl,
    })
}

/// One supercritical state line as `framework.json` lists it.
#[derive(Clone, Debug, Serialize)]
pub struct GroupReport<'a> {
    /// Index of the γ̇d group.
    pub group: usize,
    /// Mean γ̇d of its points, m/s.
    pub shear_velocity: f64,
    /// Smallest and largest γ̇d, m/s.
    pub shear_velocity_range: [f64; 2],
    /// Number of points.
    pub points: usize,
    /// Its line (`null` when not fitted).
    pub line: Option<&'a StateLine>,
}

/// A part that could not be fitted, and why.
#[derive(Clone, Debug, Serialize)]
pub struct NotFittedReport {
    /// The part.
    pub part: String,
    /// Why not.
    pub reason: String,
}

/// The fit as `granflow fit framework` writes it to framework.json (and `granflow.fit_framework`
/// returns it); the command and the Python package add their own keys (files, model, points).
#[derive(Clone, Debug, Serialize)]
pub struct FrameworkReport<'a> {
    /// The regime criterion in words.
    pub criterion: &'a str,
    /// The options of the fit.
    pub options: &'a FrameworkOptions,
    /// Counts of points and parts.
    pub counts: &'a Counts,
    /// The CSL (`null` when not fitted).
    pub csl: Option<&'a CslEstimate>,
    /// One entry per γ̇d group.
    pub supercritical_lines: Vec<GroupReport<'a>>,
    /// The CIBL points.
    pub boundary_points: &'a [BoundaryPoint],
    /// The CIBL (`null` when not fitted).
    pub cibl: Option<&'a CiblEstimate>,
    /// The parts not fitted.
    pub not_fitted: Vec<NotFittedReport>,
}

impl FrameworkFit {
    /// The report of framework.json.
    pub fn report(&self) -> FrameworkReport<'_> {
        FrameworkReport {
            criterion: &self.criterion,
            options: &self.options,
            counts: &self.counts,
            csl: self.csl.fitted(),
            supercritical_lines: self
                .groups
                .iter()
                .enumerate()
                .map(|(i, g)| GroupReport {
                    group: i,
                    shear_velocity: g.shear_velocity,
                    shear_velocity_range: [g.shear_velocity_range.0, g.shear_velocity_range.1],
                    points: g.points.len(),
                    line: g.line.fitted(),
                })
                .collect(),
            boundary_points: &self.boundary_points,
            cibl: self.cibl.fitted(),
            not_fitted: self
                .not_fitted()
                .into_iter()
                .map(|(part, reason)| NotFittedReport { part, reason })
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::points::Measured;

    fn pt(name: &str, e: f64, s: f64, gd: f64) -> DemPoint {
        DemPoint {
            name: name.into(),
            void_ratio: Measured { value: e, err: None },
            sigma_z: Measured { value: s, err: None },
            tau_xz: Measured { value: 0.4 * s, err: None },
            shear_velocity: Measured { value: gd, err: None },
            shear_rate: Measured { value: gd / 0.04, err: None },
            diameter: 0.04,
            density: 1095.0,
            granular_temperature: None,
            steady_state_found: true,
            group_value: None,
        }
    }

    #[test]
    fn ols_line_of_a_hand_computed_example() {
        // x = 1, 2, 3; y = 0.80, 0.77, 0.75: slope −0.025, intercept 0.823333…, residuals
        // (1, −2, 1)/600, s² = (6/360000)/1, var(b) = s²/2, var(a) = s²(1/3 + 4/2).
        let d: Vec<LineDatum> = [(1.0, 0.80), (2.0, 0.77), (3.0, 0.75)]
            .iter()
            .map(|&(x, y)| LineDatum::measured(x, y, None, None))
            .collect();
        let f = fit_state_line(&d, "test").expect("fit");
        let s2: f64 = 6.0 / 360_000.0;
        assert!((f.slope + 0.025).abs() < 1e-12 && (f.intercept - 0.823_333_333_333_333).abs() < 1e-12);
        assert!((f.slope_err - (s2 / 2.0).sqrt()).abs() < 1e-12);
        assert!((f.intercept_err - (s2 * (1.0 / 3.0 + 2.0)).sqrt()).abs() < 1e-12);
        assert_eq!(f.method, ErrorMethod::OrdinaryLeastSquares);
    }

    #[test]
    fn weighted_line_with_equal_errors_has_the_propagated_covariance() {
        // Exact line, σ_y = 0.01 everywhere: χ² = 0, so the scale is 1 and var(b) = σ²/Σ(x − x̄)².
        let d: Vec<LineDatum> =
            (0..5).map(|k| LineDatum::measured(k as f64, 0.9 - 0.03 * k as f64, None, Some(0.01))).collect();
        let f = fit_state_line(&d, "test").expect("fit");
        assert!((f.slope + 0.03).abs() < 1e-12);
        assert!((f.slope_err - (1e-4f64 / 10.0).sqrt()).abs() < 1e-12, "{}", f.slope_err);
        assert_eq!(f.method, ErrorMethod::WeightedLeastSquares);
        assert!(f.chi2_reduced.is_some_and(|c| c < 1e-20));
    }

    #[test]
    fn groups_join_within_the_tolerance() {
        let pts: Vec<DemPoint> = [1.0, 1.04, 0.0, 2.0, 1.06, 0.0]
            .iter()
            .enumerate()
            .map(|(i, &gd)| pt(&format!("{i}"), 0.8, 1e4, gd))
            .collect();
        let g = group_by_shear_velocity(&pts, 0.05);
        assert_eq!(g, vec![vec![2, 5], vec![0, 1], vec![4], vec![3]]);
    }

    #[test]
    fn kinetic_theory_agrees_with_itself_and_departs_from_a_doubled_stress() {
        let o = FrameworkOptions::default();
        let s = kinetic_normal_stress(&o.kinetic, 1.0, 0.381, 1095.0);
        let c = compare_with_kinetic_theory(&pt("a", 1.0, s, 0.381), &o);
        assert!(!c.departs && c.log_ratio.expect("δ").abs() < 1e-12);
        let c = compare_with_kinetic_theory(&pt("b", 1.0, 2.0 * s, 0.381), &o);
        assert!(c.departs && (c.log_ratio.expect("δ") - 2f64.log10()).abs() < 1e-12);
        let c = compare_with_kinetic_theory(&pt("c", 0.6, 1e5, 0.381), &o);
        assert!(c.departs && c.sigma_z_kinetic.is_none());
    }
}
