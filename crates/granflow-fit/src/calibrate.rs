//! Constitutive-model parameters fitted to DEM points by weighted nonlinear least squares (thesis
//! Sec. 6.3: the stress-coefficient model of Eq. 6.6–6.17 with Table 6.3; the models of Sec. 6.2,
//! Eq. 6.1–6.5; μ(I) of Jop, Forterre & Pouliquen 2006).
//!
//! # Formulation
//!
//! Every model is a map (e, γ̇d) ↦ (σz, τxz) at the particle density ρ ([`Rheology::state`]), so
//! the fit predicts **σz and τxz at each point's measured void ratio e and shear velocity γ̇d**:
//! the models' natural direction, with no inverse solve (the inverse e(σz, γ̇d) is a root search
//! per point and per trial parameter set, which fails wherever the trial model has no state at
//! the measured σz). The residuals are **logarithmic**, r = (ln(σz^model/σz^DEM),
//! ln(τxz^model/τxz^DEM)): relative errors, because the stresses of one campaign span decades
//! (the CSL σz^f = 10^{(Γ−e)/λ}, Eq. 6.7c, changes tenfold when e changes by λ ≈ 0.03), so an
//! absolute residual would be the few highest-stress points alone.
//!
//! Each point's pair of residuals is weighted by its 2 × 2 covariance, the **effective variance**
//! of the measured inputs propagated through the model (J. Orear 1982, *Least squares when both
//! variables have uncertainties*, Am. J. Phys. 50:912; D. R. Barker & L. M. Diana 1974, Am. J.
//! Phys. 42:224):
//!
//! C = diag(s_σ², s_τ²) + g_e g_eᵀ s_e² + g_v g_vᵀ s_v² + f² I,
//!
//! with s_σ = σz_err/σz, s_τ = τxz_err/τxz (the points' standard errors), s_e = e_err,
//! s_v = (γ̇d)_err, g_e = ∂(ln σz, ln τxz)/∂e and g_v = ∂(ln σz, ln τxz)/∂(γ̇d) of the model (exact,
//! by num-dual through the model's own code, including the implicit F1 of Eq. 6.16), and f a
//! relative error floor (default 1 %: the reproducibility of a DEM steady state, and what keeps
//! a point without standard errors from getting an infinite weight). The e error enters both
//! stresses at once, so C is not diagonal; the residuals are whitened by its Cholesky factor,
//! r̃ = L⁻¹r. The void ratio matters most: with λ = 0.027, e_err = 0.005 alone is a 43 % error of
//! the frictional σz. C depends on the parameters; it is held fixed during a Levenberg–Marquardt
//! run and recomputed between runs until it settles (Orear's iteration), because letting the
//! weights vary inside the objective rewards parameters that inflate C (a steeper CSL, smaller
//! λ, makes every point "less certain").
//!
//! # Algorithm
//!
//! Levenberg–Marquardt ([`lm`], written here: see its docs for why) in unconstrained coordinates:
//! a parameter with bounds (a, b) is a + (b − a)/(1 + e^{−u}), one with only a lower bound a is
//! a + e^u (so m2, m4, I*_cs, … are fitted in their logarithm). Starts: the given set (a preset
//! with the user's fixed values), every other preset that builds the model (their values of the
//! free parameters), and a fixed-seed spread of random starts around the first (SplitMix64,
//! normal steps in u). The cheapest converged run wins.
//!
//! # Derivatives
//!
//! The models are generic over a dual number in the *state* (e, γ̇d) but their parameters are
//! plain `f64` fields of `KineticParams`, `CriticalStateLine`, `Beta1Params` and every model
//! struct, which the presets, the `--params` patches, serde, the inclined-flow solver and the
//! Python bindings share. Dual numbers in the parameters would need a type parameter on each of
//! those structs and on every function of the kinetic theory, i.e. a rewrite of the rheology
//! crate. So: derivatives with respect to the **state** are exact (num-dual; they make the
//! effective variances), derivatives with respect to the **parameters** are finite differences
//! of the exact model — forward differences in u (step √ε_mach·max(1, |u|)) during the
//! iterations, central differences in the physical parameter (step 10⁻⁵·max(|θ|, 10⁻⁸),
//! one-sided at a bound) for the covariance at the optimum. `tests/calibrate.rs` checks them
//! against closed forms (Savage 1982's derivatives with respect to Γ, λ, μ_cs).
//!
//! # Errors of the parameters
//!
//! Cov(θ) = s² (JᵀJ)⁻¹ with J the Jacobian of the whitened residuals in the physical parameters
//! at the optimum and s² = Σ r̃²/(m − p) the residual variance (m residuals, p free parameters),
//! so the errors do not rest on the points' standard errors being right in scale (P. R.
//! Bevington & D. K. Robinson 2003, *Data reduction and error analysis*, Sec. 8.5, with the
//! χ²/ν scaling). Where JᵀJ is singular (parameters the points do not determine, e.g. m4 and m2
//! together, see [`parameters`]) the errors are reported as missing, not as numbers.

pub mod lm;
pub mod parameters;

use granflow_rheology::presets::{PRESET_NAMES, preset};
use granflow_rheology::{ModelKind, ParameterSet, Rheology};
use num_dual::Dual64;
use serde::Serialize;

use crate::points::{DemPoint, FitError};
use lm::{Matrix, Problem, Settings, minimize, spd_inverse};
pub use parameters::{ParameterSpec, model_parameters};

/// What to fit and how.
#[derive(Clone, Debug, PartialEq)]
pub struct FitOptions {
    /// Parameters to fix, with a value (`Some`) or at the start set's value (`None`).
    pub fixed: Vec<(String, Option<f64>)>,
    /// Parameters to free beyond the model's default free ones.
    pub freed: Vec<String>,
    /// Bounds (lower, upper) replacing a free parameter's default range.
    pub bounds: Vec<(String, f64, f64)>,
    /// Random starts beyond the given set and the other presets.
    pub random_starts: usize,
    /// Seed of the random starts.
    pub seed: u64,
    /// Standard deviation of a random start's step in the unconstrained coordinates u.
    pub start_spread: f64,
    /// Whether the other presets that build the model are tried as starts.
    pub preset_starts: bool,
    /// Relative error floor f of the effective variance (see the module docs), ≥ 0.
    pub relative_error_floor: f64,
    /// Most Levenberg–Marquardt iterations per run.
    pub max_iterations: usize,
    /// Most recomputations of the effective variances (Orear's iteration) after the first run.
    pub max_reweightings: usize,
    /// Which quantities are compared with the points.
    pub formulation: Formulation,
}

/// The residuals of a fit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Formulation {
    /// ln σz and ln τxz of the model at each point's measured (e, γ̇d) (the models' natural
    /// direction; the effective variances carry the errors of e and γ̇d).
    #[default]
    Stresses,
    /// e and ln μ of the model at each point's measured (σz, γ̇d): the void ratio of a
    /// stress-controlled test (`Rheology::void_ratio_at_stress`, the first stable crossing from
    /// the dense side) and its friction. For stress-controlled DEM points whose e hardly moves
    /// with σz (a flat CSL), σz(e) is nearly a step, so a small error in e is a large error in
    /// σz and the stress residuals are ill-conditioned; e and μ at the measured stress are not.
    /// Weights: σe² = e_err² + (f·e)² and σ_lnμ² = (μ_err/μ)² + f², f the relative error floor
    /// (the errors of σz and γ̇d are not carried through).
    VoidRatioFriction,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            fixed: Vec::new(),
            freed: Vec::new(),
            bounds: Vec::new(),
            random_starts: 4,
            seed: 2024,
            start_spread: 0.5,
            preset_starts: true,
            relative_error_floor: 0.01,
            max_iterations: 100,
            max_reweightings: 4,
            formulation: Formulation::Stresses,
        }
    }
}

/// A free parameter and its interval (lower, upper), exclusive; upper may be +∞. Where another
/// parameter bounds it (`above`/`below`, see [`ParameterSpec`]), the interval is narrowed to that
/// parameter's current value.
#[derive(Clone, Debug, PartialEq)]
pub struct FreeParameter {
    /// Key as in a `--params` file.
    pub key: String,
    /// Lower bound.
    pub lower: f64,
    /// Upper bound (may be +∞).
    pub upper: f64,
    /// Key of a parameter that is a further lower bound.
    pub above: Option<String>,
    /// Key of a parameter that is a further upper bound.
    pub below: Option<String>,
    /// Whether it moves on a logarithmic scale between its (positive) bounds.
    pub log_scale: bool,
}

/// θ(u) on (a, b): a + (b − a)/(1 + e^{−u}) for finite b, a + e^u for b = +∞;
/// exp(ln a + (ln b − ln a)/(1 + e^{−u})) on a logarithmic scale. Bounds by a change of variables
/// as in MINUIT (F. James & M. Roos 1975, Comput. Phys. Commun. 10:343, which uses an arcsine);
/// the logistic keeps the map strictly monotone, so no two u give one θ.
pub fn to_physical(u: f64, a: f64, b: f64, log_scale: bool) -> f64 {
    if log_scale {
        (a.ln() + (b.ln() - a.ln()) / (1.0 + (-u).exp())).exp()
    } else if b.is_finite() {
        a + (b - a) / (1.0 + (-u).exp())
    } else {
        a + u.exp()
    }
}

/// u(θ) on (a, b), the inverse of [`to_physical`]; θ is first moved inside the interval by 10⁻⁹
/// of its width (of θ for b = +∞).
pub fn to_unconstrained(theta: f64, a: f64, b: f64, log_scale: bool) -> f64 {
    if log_scale {
        let x = ((theta.max(f64::MIN_POSITIVE).ln() - a.ln()) / (b.ln() - a.ln())).clamp(1e-9, 1.0 - 1e-9);
        (x / (1.0 - x)).ln()
    } else if b.is_finite() {
        let x = ((theta - a) / (b - a)).clamp(1e-9, 1.0 - 1e-9);
        (x / (1.0 - x)).ln()
    } else {
        (theta - a).max(1e-9 * theta.abs().max(1e-12)).ln()
    }
}

/// Whether θ is within 10⁻⁶ of the width (of θ for b = +∞; of ln b − ln a on a logarithmic
/// scale) of a bound of (a, b).
pub fn at_bound(theta: f64, a: f64, b: f64, log_scale: bool) -> bool {
    if log_scale {
        let w = b.ln() - a.ln();
        let t = theta.max(f64::MIN_POSITIVE).ln();
        return (t - a.ln()).abs() <= 1e-6 * w || (b.ln() - t).abs() <= 1e-6 * w;
    }
    let w = if b.is_finite() { b - a } else { theta.abs().max(1e-12) };
    (theta - a).abs() <= 1e-6 * w || (b.is_finite() && (b - theta).abs() <= 1e-6 * w)
}

/// The parameter choice of a fit: which keys are free (with bounds), the set the others come
/// from, and the validated options.
#[derive(Clone, Debug, PartialEq)]
pub struct ParameterChoice {
    /// The model.
    pub model: ModelKind,
    /// The start set with the fixed values applied.
    pub base: ParameterSet,
    /// Free parameters in report order.
    pub free: Vec<FreeParameter>,
}

impl ParameterChoice {
    /// Checks the keys and bounds of `options` against `model` and applies the fixed values to
    /// `start`. Errors: unknown keys ([`FitError::Parameter`], listing the valid ones), a key both
    /// fixed and freed, bounds that are not an interval inside the parameter's range
    /// ([`FitError::Bounds`]), no free parameter, or a start set that does not build the model.
    pub fn new(model: ModelKind, start: &ParameterSet, options: &FitOptions) -> Result<Self, FitError> {
        let specs = model_parameters(model);
        let find = |key: &str| -> Result<&ParameterSpec, FitError> {
            specs.iter().find(|s| s.key == key).ok_or_else(|| FitError::Parameter {
                key: key.into(),
                reason: format!(
                    "not a parameter of {model}; its parameters are: {}",
                    specs.iter().map(|s| s.key).collect::<Vec<_>>().join(", ")
                ),
            })
        };
        let mut base = start.clone();
        for (key, value) in &options.fixed {
            find(key)?;
            if options.freed.contains(key) {
                return Err(FitError::Parameter { key: key.clone(), reason: "both fixed and freed".into() });
            }
            if let Some(v) = value {
                if !v.is_finite() {
                    return Err(FitError::Parameter {
                        key: key.clone(),
                        reason: format!("value {v} is not finite"),
                    });
                }
                if !parameters::set(&mut base, key, *v) {
                    return Err(FitError::Parameter {
                        key: key.clone(),
                        reason: "the start set has no table for it (give the whole table in --params)".into(),
                    });
                }
            }
        }
        for key in &options.freed {
            find(key)?;
        }
        let mut free = Vec::new();
        for s in specs {
            let fixed = options.fixed.iter().any(|(k, _)| k == s.key);
            let freed = options.freed.iter().any(|k| k == s.key);
            if (s.free_by_default || freed) && !fixed {
                free.push(FreeParameter {
                    key: s.key.into(),
                    lower: s.lower,
                    upper: s.upper,
                    above: s.above.map(str::to_string),
                    below: s.below.map(str::to_string),
                    log_scale: s.log_scale,
                });
            }
        }
        for (key, lo, hi) in &options.bounds {
            let s = find(key)?;
            let bad = |reason: String| FitError::Bounds { key: key.clone(), lower: *lo, upper: *hi, reason };
            if lo.is_nan() || hi.is_nan() || !lo.is_finite() || lo >= hi {
                return Err(bad("need a finite lower bound below the upper bound".into()));
            }
            if *lo < s.lower || *hi > s.upper {
                return Err(bad(format!("outside the parameter's range ({}, {})", s.lower, s.upper)));
            }
            let Some(p) = free.iter_mut().find(|p| &p.key == key) else {
                return Err(bad("the parameter is not free (free it with --free)".into()));
            };
            p.lower = *lo;
            p.upper = *hi;
        }
        if free.is_empty() {
            return Err(FitError::Parameter {
                key: "(none)".into(),
                reason: "every parameter is fixed".into(),
            });
        }
        for p in &free {
            if parameters::get(&base, &p.key).is_none() {
                return Err(FitError::Parameter {
                    key: p.key.clone(),
                    reason: "the start set has no value for it (use a preset of this model)".into(),
                });
            }
        }
        base.build(model)?;
        Ok(Self { model, base, free })
    }

    /// The interval of free parameter `k` given the values `theta` of the free parameters before
    /// it (the others come from the base set).
    pub fn interval(&self, k: usize, theta: &[f64]) -> (f64, f64) {
        let value = |key: &str| match self.free[..k].iter().position(|f| f.key == key) {
            Some(j) => theta[j],
            None => parameters::get(&self.base, key).unwrap_or(f64::NAN),
        };
        let p = &self.free[k];
        let lo = p.above.as_deref().map_or(p.lower, |key| p.lower.max(value(key)));
        let hi = p.below.as_deref().map_or(p.upper, |key| p.upper.min(value(key)));
        (lo, hi)
    }

    /// Physical parameters θ from unconstrained coordinates u.
    pub fn physical(&self, u: &[f64]) -> Vec<f64> {
        let mut theta = Vec::with_capacity(u.len());
        for (k, &x) in u.iter().enumerate() {
            let (a, b) = self.interval(k, &theta);
            theta.push(to_physical(x, a, b, self.free[k].log_scale));
        }
        theta
    }

    /// Unconstrained coordinates u of physical parameters θ.
    pub fn unconstrained(&self, theta: &[f64]) -> Vec<f64> {
        (0..theta.len())
            .map(|k| {
                let (a, b) = self.interval(k, theta);
                to_unconstrained(theta[k], a, b, self.free[k].log_scale)
            })
            .collect()
    }

    /// The free parameters' values in a set.
    pub fn values(&self, set: &ParameterSet) -> Vec<f64> {
        self.free.iter().map(|p| parameters::get(set, &p.key).unwrap_or(f64::NAN)).collect()
    }

    /// The base set with the free parameters set to `theta`.
    pub fn set_with(&self, theta: &[f64]) -> ParameterSet {
        let mut set = self.base.clone();
        for (p, &v) in self.free.iter().zip(theta) {
            parameters::set(&mut set, &p.key, v);
        }
        set
    }

    /// The model at `theta`.
    pub fn model_at(&self, theta: &[f64]) -> Result<Rheology, FitError> {
        Ok(self.set_with(theta).build(self.model)?)
    }
}

/// ∂(ln σz, ln τxz)/∂e and ∂(ln σz, ln τxz)/∂(γ̇d) of a model at a state, exact (num-dual):
/// `[[∂lnσ/∂e, ∂lnτ/∂e], [∂lnσ/∂γ̇d, ∂lnτ/∂γ̇d]]`.
pub fn log_stress_sensitivities(
    model: &Rheology,
    void_ratio: f64,
    shear_velocity: f64,
    density: f64,
) -> Result<[[f64; 2]; 2], FitError> {
    let de = model.state(Dual64::new(void_ratio, 1.0), Dual64::from(shear_velocity), density)?;
    let dv = model.state(Dual64::from(void_ratio), Dual64::new(shear_velocity, 1.0), density)?;
    let log = |x: Dual64| x.eps / x.re;
    Ok([[log(de.sigma_z), log(de.tau_xz)], [log(dv.sigma_z), log(dv.tau_xz)]])
}

/// The lower Cholesky factor (l11, l21, l22) of a point's covariance of (ln σz, ln τxz) at a
/// model (the effective variance of the module docs).
pub fn point_covariance_factor(model: &Rheology, p: &DemPoint, floor: f64) -> Result<[f64; 3], FitError> {
    let rel = |m: &crate::points::Measured| m.err.map_or(0.0, |e| e / m.value.abs());
    let (ss, st) = (rel(&p.sigma_z), rel(&p.tau_xz));
    let (se, sv) = (p.void_ratio.err.unwrap_or(0.0), p.shear_velocity.err.unwrap_or(0.0));
    let mut c = [ss * ss + floor * floor, 0.0, st * st + floor * floor];
    if se > 0.0 || sv > 0.0 {
        let g = log_stress_sensitivities(model, p.void_ratio.value, p.shear_velocity.value, p.density)?;
        // Where the model's slope is not finite (at a discontinuity such as e = e* of Eq. 6.15,
        // or where a trial set's stresses overflow) the input errors cannot be carried through:
        // the point keeps the errors of its stresses and the floor.
        let finite = g.iter().flatten().all(|x| x.is_finite());
        for (row, s) in [(g[0], se), (g[1], sv)].into_iter().filter(|_| finite) {
            c[0] += row[0] * row[0] * s * s;
            c[1] += row[0] * row[1] * s * s;
            c[2] += row[1] * row[1] * s * s;
        }
    }
    let l11 = c[0].sqrt();
    let l21 = c[1] / l11;
    let l22 = (c[2] - l21 * l21).max(1e-30 * c[2]).sqrt();
    if !(l11 > 0.0 && l22 > 0.0 && l11.is_finite() && l22.is_finite()) {
        return Err(FitError::NoFit {
            what: format!("point {}", p.name),
            reason: "its covariance is zero or not finite: give standard errors or a positive error floor"
                .into(),
        });
    }
    Ok([l11, l21, l22])
}

/// The weighted least-squares objective: whitened log residuals of σz and τxz at the points.
#[derive(Clone, Debug)]
pub struct Objective<'a> {
    /// The points.
    pub points: &'a [DemPoint],
    /// The parameter choice.
    pub choice: &'a ParameterChoice,
    /// Each point's covariance factor (held fixed during a run).
    pub factors: Vec<[f64; 3]>,
    /// The residuals compared.
    pub formulation: Formulation,
}

impl<'a> Objective<'a> {
    /// The objective with the covariances evaluated at the model `at`.
    pub fn new(
        points: &'a [DemPoint],
        choice: &'a ParameterChoice,
        at: &Rheology,
        floor: f64,
        formulation: Formulation,
    ) -> Result<Self, FitError> {
        if formulation == Formulation::VoidRatioFriction {
            let factors = points
                .iter()
                .map(|p| {
                    let se = p.void_ratio.err.unwrap_or(0.0).hypot(floor * p.void_ratio.value);
                    let rel_mu = p.tau_xz.err.map_or(0.0, |e| e / p.tau_xz.value).hypot(
                        p.sigma_z.err.map_or(0.0, |e| e / p.sigma_z.value),
                    );
                    let sm = rel_mu.hypot(floor);
                    if se > 0.0 && sm > 0.0 && se.is_finite() && sm.is_finite() {
                        Ok([se, 0.0, sm])
                    } else {
                        Err(FitError::NoFit {
                            what: format!("point {}", p.name),
                            reason: "its e or μ error is zero or not finite: give standard errors or a positive error floor".into(),
                        })
                    }
                })
                .collect::<Result<_, _>>()?;
            return Ok(Self { points, choice, factors, formulation });
        }
        let factors = points
            .iter()
            .map(|p| {
                point_covariance_factor(at, p, floor).map_err(|e| match e {
                    FitError::Rheology(e) => FitError::NoFit {
                        what: format!("the weights of point {}", p.name),
                        reason: format!("the model has no state there: {e}"),
                    },
                    other => other,
                })
            })
            .collect::<Result<_, _>>()?;
        Ok(Self { points, choice, factors, formulation })
    }

    /// Whitened residuals (2 a point: σz then τxz) at physical parameters `theta`.
    pub fn residuals(&self, theta: &[f64]) -> Result<Vec<f64>, FitError> {
        let model = self.choice.model_at(theta)?;
        let mut r = Vec::with_capacity(2 * self.points.len());
        if self.formulation == Formulation::VoidRatioFriction {
            for (p, l) in self.points.iter().zip(&self.factors) {
                let sol = model.void_ratio_at_stress(p.sigma_z.value, p.shear_velocity.value, p.density)?;
                let s = &sol.state;
                if s.tau_xz.is_nan() || s.tau_xz <= 0.0 || s.sigma_z <= 0.0 {
                    return Err(FitError::NoFit {
                        what: format!("point {}", p.name),
                        reason: format!("model τxz = {} Pa is not positive", s.tau_xz),
                    });
                }
                r.push((sol.void_ratio - p.void_ratio.value) / l[0]);
                r.push(((s.tau_xz / s.sigma_z) / p.friction()).ln() / l[2]);
            }
            return Ok(r);
        }
        for (p, l) in self.points.iter().zip(&self.factors) {
            let s = model.state(p.void_ratio.value, p.shear_velocity.value, p.density)?;
            let tau = s.tau_xz;
            if tau.is_nan() || tau <= 0.0 {
                return Err(FitError::NoFit {
                    what: format!("point {}", p.name),
                    reason: format!("model τxz = {tau} Pa is not positive"),
                });
            }
            let a = (s.sigma_z / p.sigma_z.value).ln();
            let b = (tau / p.tau_xz.value).ln();
            let w1 = a / l[0];
            r.push(w1);
            r.push((b - l[1] * w1) / l[2]);
        }
        Ok(r)
    }

    /// Jacobian of [`Self::residuals`] in the physical parameters by central differences (step
    /// 10⁻⁵·max(|θ|, 10⁻⁸); one-sided where a step would leave the bounds).
    pub fn jacobian(&self, theta: &[f64]) -> Result<Matrix, FitError> {
        let r0 = self.residuals(theta)?;
        let m = r0.len();
        let mut j = Matrix::zeros(m, theta.len());
        for k in 0..theta.len() {
            let (lower, upper) = self.choice.interval(k, theta);
            let h = 1e-5 * theta[k].abs().max(1e-8);
            let up = theta[k] + h < upper;
            let down = theta[k] - h > lower;
            let shifted = |d: f64| -> Result<Vec<f64>, FitError> {
                let mut t = theta.to_vec();
                t[k] += d;
                self.residuals(&t)
            };
            let (col, width): (Vec<f64>, f64) = match (up, down) {
                (true, true) => {
                    let (a, b) = (shifted(h)?, shifted(-h)?);
                    (a.iter().zip(&b).map(|(x, y)| x - y).collect(), 2.0 * h)
                }
                (true, false) => (shifted(h)?.iter().zip(&r0).map(|(x, y)| x - y).collect(), h),
                _ => (r0.iter().zip(&shifted(-h)?).map(|(x, y)| x - y).collect(), h),
            };
            for (i, c) in col.iter().enumerate() {
                j.set(i, k, c / width);
            }
        }
        Ok(j)
    }
}

/// The objective in unconstrained coordinates, for [`lm::minimize`].
struct Unconstrained<'b, 'a> {
    objective: &'b Objective<'a>,
}

impl Unconstrained<'_, '_> {
    fn theta(&self, u: &[f64]) -> Vec<f64> {
        self.objective.choice.physical(u)
    }
}

impl Problem for Unconstrained<'_, '_> {
    fn residuals(&self, u: &[f64]) -> Option<Vec<f64>> {
        if u.iter().any(|x| !x.is_finite()) {
            return None;
        }
        self.objective.residuals(&self.theta(u)).ok().filter(|r| r.iter().all(|x| x.is_finite()))
    }

    fn jacobian(&self, u: &[f64], r: &[f64]) -> Option<Matrix> {
        let mut j = Matrix::zeros(r.len(), u.len());
        for k in 0..u.len() {
            let h = f64::EPSILON.sqrt() * u[k].abs().max(1.0);
            let mut v = u.to_vec();
            v[k] += h;
            let (rk, step) = match self.residuals(&v) {
                Some(x) => (x, h),
                None => {
                    v[k] = u[k] - h;
                    (self.residuals(&v)?, -h)
                }
            };
            for i in 0..r.len() {
                j.set(i, k, (rk[i] - r[i]) / step);
            }
        }
        Some(j)
    }
}

/// Root-mean-square relative errors of a parameter set on the points.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ErrorSummary {
    /// √(mean ((σz^model − σz^DEM)/σz^DEM)²) over the points the model evaluates.
    pub rms_relative_error_sigma_z: f64,
    /// The same for τxz.
    pub rms_relative_error_tau_xz: f64,
    /// The same for μ = τxz/σz.
    pub rms_relative_error_friction: f64,
    /// Σ r̃² of the whitened log residuals, each set with its own effective variances (points
    /// the model evaluates).
    pub chi_square: f64,
    /// Points the model evaluates.
    pub evaluated_points: usize,
    /// Points where the model has no state, with the reason.
    pub failed_points: Vec<String>,
    /// √(mean (e^model − e^DEM)²) with e^model the model's void ratio at the point's measured
    /// (σz, γ̇d) (a stress-controlled test; `Rheology::void_ratio_at_stress`).
    pub rms_error_void_ratio: f64,
    /// √(mean ((μ^model − μ^DEM)/μ^DEM)²) at the measured (σz, γ̇d).
    pub rms_relative_error_friction_at_stress: f64,
    /// Points where the model has a state at the measured (σz, γ̇d).
    pub evaluated_points_at_stress: usize,
}

/// The fitted model's and the reference's predictions at one point, and the residuals.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PointResidual {
    /// The point's name.
    pub name: String,
    /// Measured void ratio e.
    pub void_ratio: f64,
    /// Measured shear velocity γ̇d, m/s.
    pub shear_velocity: f64,
    /// Inverse Savage number of the DEM point, σz/(ρ(γ̇d)²) (thesis Eq. 3.8).
    pub inverse_savage: f64,
    /// DEM σz, Pa.
    pub sigma_z: f64,
    /// DEM τxz, Pa.
    pub tau_xz: f64,
    /// Fitted model's σz, Pa.
    pub sigma_z_model: Option<f64>,
    /// Fitted model's τxz, Pa.
    pub tau_xz_model: Option<f64>,
    /// (σz^model − σz^DEM)/σz^DEM.
    pub sigma_z_relative_error: Option<f64>,
    /// (τxz^model − τxz^DEM)/τxz^DEM.
    pub tau_xz_relative_error: Option<f64>,
    /// Whitened residual of ln σz (the first of the point's pair).
    pub sigma_z_normalized_residual: Option<f64>,
    /// Whitened residual of ln τxz given the σz one.
    pub tau_xz_normalized_residual: Option<f64>,
    /// Standard deviation of ln σz in the effective variance.
    pub sigma_z_log_sd: f64,
    /// Standard deviation of ln τxz in the effective variance.
    pub tau_xz_log_sd: f64,
    /// Flow regime of the fitted model's state.
    pub regime: Option<String>,
    /// Reference set's σz, Pa.
    pub reference_sigma_z: Option<f64>,
    /// Reference set's τxz, Pa.
    pub reference_tau_xz: Option<f64>,
    /// Why a model has no state here, if it has none.
    pub note: Option<String>,
}

/// One parameter of the fitted set.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FittedParameter {
    /// Key as in a `--params` file.
    pub key: String,
    /// Symbol and meaning.
    pub meaning: String,
    /// Fitted (or fixed) value.
    pub value: f64,
    /// Whether it was fitted.
    pub free: bool,
    /// Standard error (free parameters not at a bound whose error the points determine).
    pub standard_error: Option<f64>,
    /// Lower bound of the fit (free parameters).
    pub lower: Option<f64>,
    /// Upper bound (free parameters; `None` also for +∞).
    pub upper: Option<f64>,
    /// Whether the value ended at a bound (its error is then not meaningful).
    pub at_bound: bool,
    /// Value in the start set.
    pub start: f64,
    /// Value in the reference set.
    pub reference: Option<f64>,
}

/// How one start ended.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StartOutcome {
    /// Where it came from (`preset table-6.3`, `random 2`, …).
    pub name: String,
    /// Final ½ Σ r̃² (with the first weights), `None` if the start could not be evaluated.
    pub cost: Option<f64>,
    /// Iterations.
    pub iterations: usize,
    /// Whether a convergence test was met.
    pub converged: bool,
    /// Why it stopped.
    pub reason: String,
    /// The free parameters where it stopped (where it started, if it could not be evaluated).
    pub values: Vec<f64>,
}

/// The result of a calibration.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Calibration {
    /// The model.
    pub model: ModelKind,
    /// Points used.
    pub points: usize,
    /// Residuals (2 a point).
    pub residuals: usize,
    /// Free parameters.
    pub free_parameters: usize,
    /// Residual variance s² = Σ r̃²/(m − p) at the optimum (≈ 1 when the points' errors and the
    /// floor describe the scatter).
    pub residual_variance: f64,
    /// Every parameter of the model, free and fixed, in the order of [`model_parameters`].
    pub parameters: Vec<FittedParameter>,
    /// Keys of the correlation matrix's rows and columns (the free parameters).
    pub correlation_keys: Vec<String>,
    /// Correlation matrix of the free parameters (`None` entries where JᵀJ is singular and in
    /// the rows and columns of parameters at a bound).
    pub correlation: Vec<Vec<Option<f64>>>,
    /// Errors of the fitted set.
    pub fit: ErrorSummary,
    /// Name of the reference set.
    pub reference_name: Option<String>,
    /// Errors of the reference set on the same points.
    pub reference: Option<ErrorSummary>,
    /// Every start tried.
    pub starts: Vec<StartOutcome>,
    /// Effective-variance recomputations done after the first run.
    pub reweightings: usize,
    /// Remarks (singular Jacobian, parameters at bounds, unsettled weights).
    pub notes: Vec<String>,
    /// The fitted parameter set (start set with the fitted values).
    pub parameter_set: ParameterSet,
    /// Per-point predictions and residuals.
    pub point_residuals: Vec<PointResidual>,
}

/// SplitMix64 (G. Steele, D. Lea, C. Flood 2014, *Fast splittable pseudorandom number
/// generators*, OOPSLA): the fixed-seed stream of the random starts.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// Standard normal by Box–Muller.
    fn normal(&mut self) -> f64 {
        let (a, b) = (self.uniform(), self.uniform());
        (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
    }
}

/// Errors of a parameter set on the points (for the fitted and the reference set alike).
pub fn error_summary(model: &Rheology, points: &[DemPoint], floor: f64) -> ErrorSummary {
    let (mut s2, mut t2, mut m2, mut chi, mut n) = (0.0, 0.0, 0.0, 0.0, 0usize);
    let mut failed = Vec::new();
    for p in points {
        let eval = || -> Result<(f64, f64, f64), FitError> {
            let s = model.state(p.void_ratio.value, p.shear_velocity.value, p.density)?;
            let l = point_covariance_factor(model, p, floor)?;
            let a = (s.sigma_z / p.sigma_z.value).ln();
            let b = (s.tau_xz / p.tau_xz.value).ln();
            let w1 = a / l[0];
            let w2 = (b - l[1] * w1) / l[2];
            Ok((s.sigma_z, s.tau_xz, w1 * w1 + w2 * w2))
        };
        match eval() {
            Ok((sz, tx, c)) if c.is_finite() => {
                s2 += ((sz - p.sigma_z.value) / p.sigma_z.value).powi(2);
                t2 += ((tx - p.tau_xz.value) / p.tau_xz.value).powi(2);
                m2 += ((tx / sz - p.friction()) / p.friction()).powi(2);
                chi += c;
                n += 1;
            }
            Ok(_) => failed.push(format!("{}: τxz of the model is not positive", p.name)),
            Err(e) => failed.push(format!("{}: {e}", p.name)),
        }
    }
    let rms = |x: f64| if n > 0 { (x / n as f64).sqrt() } else { f64::NAN };
    let (mut e2, mut mu2, mut ns) = (0.0, 0.0, 0usize);
    for p in points {
        if let Ok(sol) = model.void_ratio_at_stress(p.sigma_z.value, p.shear_velocity.value, p.density)
            && sol.state.sigma_z > 0.0
            && sol.state.tau_xz > 0.0
        {
            e2 += (sol.void_ratio - p.void_ratio.value).powi(2);
            mu2 += ((sol.state.tau_xz / sol.state.sigma_z - p.friction()) / p.friction()).powi(2);
            ns += 1;
        }
    }
    let rms_s = |x: f64| if ns > 0 { (x / ns as f64).sqrt() } else { f64::NAN };
    ErrorSummary {
        rms_error_void_ratio: rms_s(e2),
        rms_relative_error_friction_at_stress: rms_s(mu2),
        evaluated_points_at_stress: ns,
        rms_relative_error_sigma_z: rms(s2),
        rms_relative_error_tau_xz: rms(t2),
        rms_relative_error_friction: rms(m2),
        chi_square: chi,
        evaluated_points: n,
        failed_points: failed,
    }
}

/// Checks the points a fit needs: enough of them for the free parameters (2 residuals a point,
/// at least one degree of freedom), τxz > 0 (log residuals), finite positive standard errors.
pub fn check_points(points: &[DemPoint], free_parameters: usize, what: &str) -> Result<(), FitError> {
    if 2 * points.len() <= free_parameters {
        return Err(FitError::NotEnoughPoints {
            what: what.into(),
            reason: format!(
                "{} points give {} residuals (σz and τxz each), not more than the {free_parameters} free \
                 parameters",
                points.len(),
                2 * points.len()
            ),
        });
    }
    for p in points {
        if p.tau_xz.value.is_nan() || p.tau_xz.value <= 0.0 {
            return Err(FitError::OutOfRange {
                field: format!("point {}: tau_xz", p.name),
                value: p.tau_xz.value,
                expected: "> 0 (the residuals are ln(τxz^model/τxz^DEM))".into(),
            });
        }
        if p.shear_velocity.value.is_nan() || p.shear_velocity.value <= 0.0 {
            return Err(FitError::OutOfRange {
                field: format!("point {}: shear_velocity", p.name),
                value: p.shear_velocity.value,
                expected: "> 0 m/s (the models describe flowing states)".into(),
            });
        }
    }
    Ok(())
}

/// Fits the free parameters of `choice` to the points. `reference` is a set to compare with on
/// the same points (e.g. the thesis's Table 6.3 for the stress-coefficient model), with its name.
pub fn calibrate(
    points: &[DemPoint],
    choice: &ParameterChoice,
    reference: Option<(&str, &ParameterSet)>,
    options: &FitOptions,
) -> Result<Calibration, FitError> {
    let what = format!("{} parameters", choice.model);
    check_points(points, choice.free.len(), &what)?;
    if !(options.relative_error_floor >= 0.0 && options.relative_error_floor.is_finite()) {
        return Err(FitError::OutOfRange {
            field: "relative error floor".into(),
            value: options.relative_error_floor,
            expected: "≥ 0, finite".into(),
        });
    }
    let floor = options.relative_error_floor;
    let settings = Settings { max_iterations: options.max_iterations, ..Settings::default() };

    // Starts: the given set, the other presets, the random spread (all in u).
    let theta0 = choice.values(&choice.base);
    let u0 = choice.unconstrained(&theta0);
    let mut starts: Vec<(String, Vec<f64>)> = vec![("start set".into(), u0.clone())];
    if options.preset_starts {
        for name in PRESET_NAMES {
            let Some(set) = preset(name) else { continue };
            if set.build(choice.model).is_err() {
                continue;
            }
            let u = choice.unconstrained(&choice.values(&set));
            if u.iter().all(|x| x.is_finite()) && !starts.iter().any(|(_, s)| s == &u) {
                starts.push((format!("preset {name}"), u));
            }
        }
    }
    let mut rng = SplitMix64(options.seed);
    for k in 0..options.random_starts {
        let u: Vec<f64> = u0.iter().map(|x| x + options.start_spread * rng.normal()).collect();
        starts.push((format!("random {}", k + 1), u));
    }

    // Weights at the start set (or, if it has no state at some point, at the first start that does).
    let mut objective =
        Objective::new(points, choice, &choice.model_at(&theta0)?, floor, options.formulation);
    for (_, u) in starts.iter().skip(1) {
        if objective.is_ok() {
            break;
        }
        if let Ok(model) = choice.model_at(&choice.physical(u))
            && let Ok(o) = Objective::new(points, choice, &model, floor, options.formulation)
        {
            objective = Ok(o);
        }
    }
    let mut objective = objective?;
    let mut outcomes = Vec::new();
    let mut best: Option<lm::Outcome> = None;
    for (name, u) in &starts {
        let problem = Unconstrained { objective: &objective };
        match minimize(&problem, u, &settings) {
            Some(o) => {
                outcomes.push(StartOutcome {
                    name: name.clone(),
                    cost: Some(o.cost),
                    iterations: o.iterations,
                    converged: o.converged,
                    reason: o.reason.clone(),
                    values: problem.theta(&o.u),
                });
                let better = best.as_ref().is_none_or(|b| o.cost < b.cost);
                if better {
                    best = Some(o);
                }
            }
            None => outcomes.push(StartOutcome {
                name: name.clone(),
                cost: None,
                iterations: 0,
                converged: false,
                reason: first_failure(&objective, &problem.theta(u)),
                values: problem.theta(u),
            }),
        }
    }
    let Some(mut best) = best else {
        return Err(FitError::NoFit {
            what,
            reason: format!(
                "the model has no state at some point for every start ({})",
                outcomes.first().map_or(String::new(), |o| o.reason.clone())
            ),
        });
    };

    // Orear's iteration: recompute the effective variances at the optimum and refit.
    let mut notes = Vec::new();
    let mut reweightings = 0;
    let has_input_errors = options.formulation == Formulation::Stresses
        && points.iter().any(|p| p.void_ratio.err.is_some() || p.shear_velocity.err.is_some());
    if has_input_errors {
        let mut settled = false;
        for _ in 0..options.max_reweightings {
            let theta = choice.physical(&best.u);
            let next = Objective::new(points, choice, &choice.model_at(&theta)?, floor, options.formulation)?;
            let change = objective
                .factors
                .iter()
                .zip(&next.factors)
                .flat_map(|(a, b)| [(a[0] - b[0]) / a[0], (a[2] - b[2]) / a[2]])
                .fold(0.0f64, |m, x| m.max(x.abs()));
            objective = next;
            if change < 1e-3 {
                settled = true;
                break;
            }
            reweightings += 1;
            let problem = Unconstrained { objective: &objective };
            if let Some(o) = minimize(&problem, &best.u, &settings) {
                best = o;
            }
        }
        if !settled {
            notes.push(format!(
                "the effective variances changed by more than 0.1 % in the last of {reweightings} \
                 recomputations"
            ));
        }
    }
    if !best.converged {
        notes.push(format!("the best run did not converge: {}", best.reason));
    }

    let theta = choice.physical(&best.u);
    let fitted_set = choice.set_with(&theta);
    let fitted = fitted_set.build(choice.model)?;
    let r = objective.residuals(&theta)?;
    let (m, p) = (r.len(), theta.len());
    let chi2: f64 = r.iter().map(|x| x * x).sum();
    let residual_variance = chi2 / (m - p) as f64;

    // Covariance s²(JᵀJ)⁻¹ in the physical parameters, over the free parameters that are not at
    // a bound (those are held there, as fixed ones: a bound is not a Gaussian error).
    let bound_hit: Vec<bool> = (0..p)
        .map(|k| {
            let (a, b) = choice.interval(k, &theta);
            at_bound(theta[k], a, b, choice.free[k].log_scale)
        })
        .collect();
    let active: Vec<usize> = (0..p).filter(|&k| !bound_hit[k]).collect();
    let covariance = objective.jacobian(&theta).ok().and_then(|j| {
        let mut sub = Matrix::zeros(j.rows, active.len());
        for i in 0..j.rows {
            for (c, &k) in active.iter().enumerate() {
                sub.set(i, c, j.get(i, k));
            }
        }
        spd_inverse(&sub.gram())
    });
    if covariance.is_none() && !active.is_empty() {
        notes.push(
            "JᵀJ is singular at the optimum: the points do not determine every free parameter (no \
             standard errors or correlations); fix some of them"
                .into(),
        );
    }
    let cov = |a: usize, b: usize| -> Option<f64> {
        let (i, j) = (active.iter().position(|&k| k == a)?, active.iter().position(|&k| k == b)?);
        covariance.as_ref().map(|c| c.get(i, j))
    };
    let se: Vec<Option<f64>> =
        (0..p).map(|k| cov(k, k).map(|v| (residual_variance * v).sqrt()).filter(|x| x.is_finite())).collect();
    let correlation: Vec<Vec<Option<f64>>> = (0..p)
        .map(|a| (0..p).map(|b| Some(cov(a, b)? / (cov(a, a)? * cov(b, b)?).sqrt())).collect())
        .collect();

    let reference_model = match reference {
        Some((_, set)) => Some(set.build(choice.model)?),
        None => None,
    };
    let mut parameters_out = Vec::new();
    for s in model_parameters(choice.model) {
        let k = choice.free.iter().position(|f| f.key == s.key);
        let value = parameters::get(&fitted_set, s.key).unwrap_or(f64::NAN);
        let bounds = k.map(|k| choice.interval(k, &theta));
        let at_bound = bounds.is_some_and(|(a, b)| at_bound(value, a, b, s.log_scale));
        if at_bound {
            notes.push(format!(
                "{} = {value} is at a bound of the fit: held there for the errors of the others (no \
                 standard error)",
                s.key
            ));
        }
        parameters_out.push(FittedParameter {
            key: s.key.into(),
            meaning: s.meaning.into(),
            value,
            free: k.is_some(),
            standard_error: k.and_then(|k| se[k]),
            lower: bounds.map(|b| b.0),
            upper: bounds.and_then(|b| b.1.is_finite().then_some(b.1)),
            at_bound,
            start: parameters::get(&choice.base, s.key).unwrap_or(f64::NAN),
            reference: reference.and_then(|(_, set)| parameters::get(set, s.key)),
        });
    }

    let point_residuals = points
        .iter()
        .enumerate()
        .map(|(i, pt)| {
            let state = fitted.state(pt.void_ratio.value, pt.shear_velocity.value, pt.density);
            let reference_state = reference_model
                .as_ref()
                .map(|m| m.state(pt.void_ratio.value, pt.shear_velocity.value, pt.density));
            let l = objective.factors[i];
            let (sm, tm) = match &state {
                Ok(s) => (Some(s.sigma_z), Some(s.tau_xz)),
                Err(_) => (None, None),
            };
            let mut note = state.as_ref().err().map(|e| format!("fitted model: {e}"));
            if let Some(Err(e)) = &reference_state {
                note = Some(format!("{}reference: {e}", note.map(|n| n + "; ").unwrap_or_default()));
            }
            let ok_ref = reference_state.as_ref().and_then(|s| s.as_ref().ok());
            PointResidual {
                name: pt.name.clone(),
                void_ratio: pt.void_ratio.value,
                shear_velocity: pt.shear_velocity.value,
                inverse_savage: pt.inverse_savage(),
                sigma_z: pt.sigma_z.value,
                tau_xz: pt.tau_xz.value,
                sigma_z_model: sm,
                tau_xz_model: tm,
                sigma_z_relative_error: sm.map(|x| (x - pt.sigma_z.value) / pt.sigma_z.value),
                tau_xz_relative_error: tm.map(|x| (x - pt.tau_xz.value) / pt.tau_xz.value),
                sigma_z_normalized_residual: Some(r[2 * i]),
                tau_xz_normalized_residual: Some(r[2 * i + 1]),
                sigma_z_log_sd: l[0],
                tau_xz_log_sd: (l[1] * l[1] + l[2] * l[2]).sqrt(),
                regime: state.as_ref().ok().map(|s| s.regime.to_string()),
                reference_sigma_z: ok_ref.map(|s| s.sigma_z),
                reference_tau_xz: ok_ref.map(|s| s.tau_xz),
                note,
            }
        })
        .collect();

    Ok(Calibration {
        model: choice.model,
        points: points.len(),
        residuals: m,
        free_parameters: p,
        residual_variance,
        parameters: parameters_out,
        correlation_keys: choice.free.iter().map(|f| f.key.clone()).collect(),
        correlation,
        fit: error_summary(&fitted, points, floor),
        reference_name: reference.map(|(n, _)| n.to_string()),
        reference: reference_model.as_ref().map(|m| error_summary(m, points, floor)),
        starts: outcomes,
        reweightings,
        notes,
        parameter_set: fitted_set,
        point_residuals,
    })
}

/// Why the residuals cannot be evaluated at `theta` (the first failing point).
fn first_failure(objective: &Objective<'_>, theta: &[f64]) -> String {
    match objective.residuals(theta) {
        Err(e) => e.to_string(),
        Ok(r) if r.iter().any(|x| !x.is_finite()) => "a residual is not finite".into(),
        Ok(_) => "no evaluable step".into(),
    }
}

impl Calibration {
    /// The fitted value of a parameter.
    pub fn value(&self, key: &str) -> Option<f64> {
        self.parameters.iter().find(|p| p.key == key).map(|p| p.value)
    }

    /// The standard error of a free parameter.
    pub fn standard_error(&self, key: &str) -> Option<f64> {
        self.parameters.iter().find(|p| p.key == key).and_then(|p| p.standard_error)
    }
}

/// The default preset of a model: the thesis's set for it (Tables 6.1–6.3) or Jop et al. (2006).
pub fn default_preset(kind: ModelKind) -> &'static str {
    match kind {
        ModelKind::StressCoefficient => "table-6.3",
        ModelKind::Savage1982 | ModelKind::Louge2003 => "table-6.1",
        ModelKind::Savage1998 => "table-6.2",
        ModelKind::MuI => "jop-2006",
    }
}

/// The fitted model's parameters as a `--params` file: every parameter the model reads, so that
/// `granflow state --model M --preset P --params params.toml` gives the fitted model on any
/// preset P that builds M.
pub fn params_patch(
    kind: ModelKind,
    set: &ParameterSet,
    source: String,
) -> granflow_rheology::ParameterPatch {
    use granflow_rheology::ParameterPatch;
    use granflow_rheology::patch::{Beta1Patch, CriticalStatePatch, MuIPatch};
    let csl = set.critical_state;
    let full_csl = Some(CriticalStatePatch {
        gamma: Some(csl.gamma),
        lambda: Some(csl.lambda),
        friction: Some(csl.friction),
        friction_angle_deg: None,
    });
    let mut p = ParameterPatch { source: Some(source), ..ParameterPatch::default() };
    match kind {
        ModelKind::StressCoefficient => {
            p.max_solid_fraction = Some(set.max_solid_fraction);
            p.restitution = set.restitution;
            p.random_loose_void_ratio = set.random_loose_void_ratio;
            p.quasi_static_inertial_number = set.quasi_static_inertial_number;
            p.critical_state = full_csl;
            p.beta1 = set.beta1.map(|b| Beta1Patch {
                m1: Some(b.m1),
                m2: Some(b.m2),
                m3: Some(b.m3),
                m4: Some(b.m4),
                m5: Some(b.m5),
            });
        }
        ModelKind::Savage1982 | ModelKind::Louge2003 => {
            p.max_solid_fraction = Some(set.max_solid_fraction);
            p.restitution = set.restitution;
            p.critical_state = full_csl;
        }
        ModelKind::Savage1998 => {
            p.max_solid_fraction = Some(set.max_solid_fraction);
            p.ad_product = Some(set.ad_product.unwrap_or(csl.friction.powi(2)));
            p.critical_state = Some(CriticalStatePatch {
                gamma: Some(csl.gamma),
                lambda: Some(csl.lambda),
                ..CriticalStatePatch::default()
            });
        }
        ModelKind::MuI => {
            p.mu_i = set.mu_i.map(|m| MuIPatch {
                static_friction: Some(m.static_friction),
                limit_friction: Some(m.limit_friction),
                reference_inertial_number: Some(m.reference_inertial_number),
                max_solid_fraction: Some(m.max_solid_fraction),
                min_solid_fraction: Some(m.min_solid_fraction),
            });
        }
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transforms_invert_and_stay_inside_their_bounds() {
        for (a, b, log) in [(0.3, 0.74, false), (0.0, f64::INFINITY, false), (1e-6, 1e8, true)] {
            for theta in [0.31, 0.5, 0.73, 250.0, 1e-5] {
                if theta <= a || theta >= b {
                    continue;
                }
                let u = to_unconstrained(theta, a, b, log);
                let back = to_physical(u, a, b, log);
                assert!((back - theta).abs() <= 1e-9 * theta, "({a}, {b}) {theta} -> {u} -> {back}");
            }
            for u in [-30.0, -1.0, 0.0, 1.0, 30.0] {
                let t = to_physical(u, a, b, log);
                assert!(t >= a && t <= b, "({a}, {b}) u = {u}: {t}");
            }
        }
        assert!(at_bound(1e8, 1e-6, 1e8, true) && !at_bound(250.0, 1e-6, 1e8, true));
        assert!(at_bound(0.74, 0.3, 0.74, false) && !at_bound(0.6, 0.3, 0.74, false));
    }

    #[test]
    fn random_starts_are_reproducible_normals() {
        let draw = |seed| {
            let mut r = SplitMix64(seed);
            (0..2000).map(|_| r.normal()).collect::<Vec<_>>()
        };
        let (a, b) = (draw(7), draw(7));
        assert_eq!(a, b);
        assert_ne!(a, draw(8));
        let mean = a.iter().sum::<f64>() / a.len() as f64;
        let var = a.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / a.len() as f64;
        // 2000 draws: the mean is within 4/√2000 ≈ 0.09 of 0, the variance within 0.15 of 1.
        assert!(mean.abs() < 0.09 && (var - 1.0).abs() < 0.15, "{mean} {var}");
    }
}
