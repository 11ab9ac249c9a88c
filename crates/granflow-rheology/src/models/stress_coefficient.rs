//! The thesis's unified stress-coefficient model (Sec. 6.3, Eq. 6.6–6.17, Table 6.3).
//!
//! A unit volume at an intermediate state (e, γ̇d) holds particle clusters at the critical state
//! (e_cs) and colliding particles at the collisional–intermediate boundary (e_c); their volume
//! fractions are F2 = 1 − F1 and F1. The total stresses are the frictional and kinetic/collisional
//! stresses at (e, γ̇d) weighted by the stress coefficients (Eq. 6.9):
//!
//! σz = β2 σz^f(e) + β3 σz^{k/c}(e, γ̇d),  τxz = β2 τ^f(e) + β1 τ^{k/c}(e, γ̇d),
//!
//! with σz^f(e) = 10^{(Γ−e)/λ} (Eq. 6.7c), τ^f = μ_cs σz^f, σz^{k/c} = ρ g1 T, τ^{k/c} = ρ g2 γ̇d √T
//! (Eq. 6.8a–b) and T = β1 (g2/g5)(γ̇d)² (Eq. 6.14). The coefficients are
//!
//! - β1 = 1 + m4 exp((e* − e)/m5)/(m1 + m2 (γ̇d)^{m3}) for e < e*, 1 for e ≥ e* (Eq. 6.15, with the
//!   switch max(0, (e*−e)/|e*−e|) read as 1 for e < e* and 0 for e ≥ e*: docs/thesis-conventions.md,
//!   "The β1 switch at e = e*"; the model is discontinuous at e = e* and is not smoothed); γ̇d in
//!   m/s, as in the thesis;
//! - F1 the smallest root in (0, 1) of Eq. 6.16 (the physical branch connected to F1 → 0 as
//!   γ̇d → 0: docs/thesis-conventions.md, "The root of Eq. 6.16 for F1"), found by a bracketing
//!   scan and refined to machine precision;
//! - e_cs = min(e*, (1 − F1)/(v_s − min(v_s, v_s*) F1) − 1) (Eq. 6.12b);
//! - β2 = (1 − F1) 10^{(e − e_cs)/λ} (Eq. 6.9e);
//! - β3 from Eq. 6.17.
//!
//! For e ≥ e* the flow is purely collisional: F1 = 1, β1 = 1, β2 = 0, β3 = 1 (Sec. 6.3.2;
//! docs/thesis-conventions.md, "Purely collisional states, e ≥ e*").
//!
//! Derivatives: F1 is an implicit function of (e, γ̇d); its derivatives come from
//! `num_dual::implicit_derivative` applied to the same residual code, so every output carries
//! exact derivatives of the order of the dual type used.
//!
//! Parameters follow the equations: Γ and λ of the CSL (Eq. 6.7, 6.9e) are kept separate from e*
//! and m5 of Eq. 6.15 (the thesis's MATLAB code writes e* and m5 in place of Γ and λ; in every
//! thesis parameter set they are equal: docs/thesis-conventions.md, "Γ, λ and e*, m5 in App. B").

use num_dual::{Dual, Dual64, implicit_derivative};
use serde::{Deserialize, Serialize};

use super::{assemble_state, check_flow_inputs, finite, min_re};
use crate::Scalar;
use crate::critical_state::CriticalStateLine;
use crate::error::{Bounds, Result, RheologyError, check_param};
use crate::kinetic::{KineticParams, solid_fraction};
use crate::state::{ModelState, StressCoefficients};

/// Constants m1…m5 of the empirical β1 of Eq. 6.15, with γ̇d in m/s.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Beta1Params {
    /// m1 > 0: keeps β1 finite as γ̇d → 0 (the thesis assigns it a small value, 0.01).
    pub m1: f64,
    /// m2 ≥ 0: weight of the rate term m2 (γ̇d)^{m3}, (m/s)^{−m3}.
    pub m2: f64,
    /// m3 ≥ 0: exponent of γ̇d in the rate term.
    pub m3: f64,
    /// m4 ≥ 0: weight of the frictional term m4 exp((e* − e)/m5).
    pub m4: f64,
    /// m5 > 0: void-ratio scale of the frictional term.
    pub m5: f64,
}

/// Parameters of the stress-coefficient model (Table 6.3 for the framework; Tables 6.4–6.6 for
/// inclined flow).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StressCoefficient {
    /// Kinetic-theory parameters v_s^m and ε.
    pub kinetic: KineticParams,
    /// Critical state line Γ, λ and μ_cs of the particle clusters.
    pub critical_state: CriticalStateLine,
    /// e*: random loose packing void ratio (the horizontal CIBL of Sec. 6.3.2), in
    /// (e^m, ∞); v_s* = 1/(1 + e*) must be below v_s^m.
    pub random_loose_void_ratio: f64,
    /// I*_cs = γ̇*_cs d √(ρ/τxz): inertial number of the quasi-static–intermediate boundary
    /// (Sec. 6.3.2), dimensionless, ≥ 0.
    pub quasi_static_inertial_number: f64,
    /// m1…m5 of Eq. 6.15.
    pub beta1: Beta1Params,
}

/// Values of the F1 residual at one trial F1 (all in the same scalar type).
struct F1Eval<T> {
    /// G = RHS of Eq. 6.16 − β1.
    residual: T,
    /// X = √ρ γ̇d τxz − β2 τ^f(e) I*_cs √τxz; Eq. 6.16 is real only for X > 0.
    x: T,
}

/// The F1-independent factors of Eq. 6.16 at one state (see `StressCoefficient::f1_factors`).
struct F1Factors<T> {
    e: T,
    v: T,
    gd: T,
    beta1: T,
    tau_f: T,
    g5: T,
    g2_c: T,
    tau_kc: T,
    /// g2 · min(g5(e*), g5)^{1/9} · (ρ(γ̇d)²)^{2/3}.
    denominator: T,
}

/// Grid on which the smallest root of Eq. 6.16 is bracketed: 4 points a decade on [1e-14, 1e-2],
/// steps of 0.005 on [0.01, 0.995], then 4 points a decade in 1 − F1 from 10^-2.5 down to 1e-9.
/// Strictly increasing and inside (0, 1): F1 = 1 itself is never tried (G there belongs to no
/// root), and the geometric tail brackets the steep rises of G that some parameter sets show
/// within 10⁻³ of F1 = 1, which a step of 0.005 would jump over.
fn f1_grid() -> impl Iterator<Item = f64> {
    let logs = (0..48).map(|k| 10f64.powf(-14.0 + 0.25 * k as f64));
    let lins = (0..=197).map(|k| 0.01 + 0.005 * k as f64);
    let tail = (0..=26).map(|k| 1.0 - 10f64.powf(-2.5 - 0.25 * k as f64));
    logs.chain(lins).chain(tail)
}

impl StressCoefficient {
    /// Checks every parameter, including e* > e^m (v_s* < v_s^m).
    pub fn validate(&self) -> Result<()> {
        self.kinetic.validate()?;
        self.critical_state.validate()?;
        let e_min = self.kinetic.min_void_ratio();
        check_param(
            "random_loose_void_ratio",
            self.random_loose_void_ratio,
            e_min,
            f64::INFINITY,
            Bounds::Open,
            "",
        )?;
        check_param(
            "quasi_static_inertial_number",
            self.quasi_static_inertial_number,
            0.0,
            f64::INFINITY,
            Bounds::OpenHigh,
            "",
        )?;
        let b = &self.beta1;
        check_param("beta1.m1", b.m1, 0.0, f64::INFINITY, Bounds::Open, "")?;
        check_param("beta1.m2", b.m2, 0.0, f64::INFINITY, Bounds::OpenHigh, "")?;
        check_param("beta1.m3", b.m3, 0.0, f64::INFINITY, Bounds::OpenHigh, "")?;
        check_param("beta1.m4", b.m4, 0.0, f64::INFINITY, Bounds::OpenHigh, "")?;
        check_param("beta1.m5", b.m5, 0.0, f64::INFINITY, Bounds::Open, "")
    }

    /// Random loose packing solid fraction v_s* = 1/(1 + e*) (Eq. 6.10b).
    pub fn random_loose_solid_fraction(&self) -> f64 {
        solid_fraction(self.random_loose_void_ratio)
    }

    /// β1 of Eq. 6.15 at void ratio e and shear velocity γ̇d (m/s).
    pub fn beta1<D: Scalar>(&self, void_ratio: D, shear_velocity: D) -> D {
        if void_ratio.re() >= self.random_loose_void_ratio {
            return D::one();
        }
        let b = &self.beta1;
        let rate = shear_velocity.powf(b.m3) * b.m2 + b.m1;
        ((-void_ratio + self.random_loose_void_ratio) / b.m5).exp() * b.m4 / rate + 1.0
    }

    /// e_cs of Eq. 6.12b for e < e* (where min(v_s, v_s*) = v_s*; the bound e* is then inactive:
    /// v_s ≥ v_s* makes (v_s − v_s* F1)/(1 − F1) ≥ v_s*).
    fn critical_void_ratio<T: Scalar>(&self, f1: T, v: T) -> T {
        (-f1 + 1.0) / (v - f1 * self.random_loose_solid_fraction()) - 1.0
    }

    /// β2 of Eq. 6.9e.
    fn beta2<T: Scalar>(&self, f1: T, e: T, e_cs: T) -> T {
        (-f1 + 1.0) * ((e - e_cs) * (std::f64::consts::LN_10 / self.critical_state.lambda)).exp()
    }

    /// The factors of Eq. 6.16 that do not depend on F1, at (e, γ̇d): computed once per state,
    /// because the root scan evaluates the residual at up to ~300 trial F1 and these factors hold
    /// the costly kinetic functions. Every operation is the one [`Self::f1_eval`] performed before
    /// the factors were hoisted, in the same order, so the results are bitwise unchanged.
    fn f1_factors<T: Scalar>(&self, e: T, gd: T, density: f64) -> F1Factors<T> {
        let kt = &self.kinetic;
        let v = solid_fraction(e);
        let v_star = T::from(self.random_loose_solid_fraction());
        let beta1 = self.beta1(e, gd);
        let tau_f = self.critical_state.frictional_shear_stress(e);
        let (g2, g5) = (kt.g2(v), kt.g5(v));
        let g2_c = min_re(kt.g2(v_star), g2);
        let g5_c = min_re(kt.g5(v_star), g5);
        // β1 τ^{k/c} with T of Eq. 6.14: β1^{3/2} ρ g2^{3/2} g5^{-1/2} (γ̇d)².
        let tau_kc = (beta1 * g2).powf(1.5) / g5.sqrt() * gd * gd * density;
        let denominator = g2 * g5_c.powf(1.0 / 9.0) * (gd * gd * density).powf(2.0 / 3.0);
        F1Factors { e, v, gd, beta1, tau_f, g5, g2_c, tau_kc, denominator }
    }

    /// Residual of Eq. 6.16 (RHS − β1) and X at a trial F1, from the factors of the state.
    fn f1_eval_with<T: Scalar>(&self, c: &F1Factors<T>, f1: T, density: f64) -> F1Eval<T> {
        let e_cs = self.critical_void_ratio(f1, c.v);
        let beta2 = self.beta2(f1, c.e, e_cs);
        let tau = beta2 * c.tau_f + c.tau_kc;
        let x =
            c.gd * tau * density.sqrt() - beta2 * c.tau_f * self.quasi_static_inertial_number * tau.sqrt();
        let rhs = (f1.powf(2.0 / 3.0) * c.g2_c * c.g5).cbrt() * x.powf(4.0 / 9.0) / c.denominator;
        F1Eval { residual: rhs - c.beta1, x }
    }

    /// Residual of Eq. 6.16 (RHS − β1) and X at a trial F1, generic so that the same code serves
    /// the f64 scan and the implicit derivative.
    fn f1_eval<T: Scalar>(&self, f1: T, e: T, gd: T, density: f64) -> F1Eval<T> {
        self.f1_eval_with(&self.f1_factors(e, gd, density), f1, density)
    }

    /// The smallest root F1 ∈ (0, 1) of Eq. 6.16 at (e, γ̇d) for e < e*, in f64.
    ///
    /// The residual G(F1) = RHS − β1 is −β1 < 0 as F1 → 0⁺. A scan over `f1_grid` finds the
    /// first sign change; where G rises to a local maximum between grid points and falls again
    /// (a pair of close roots) the maximum is located by golden-section search. The bracket is
    /// refined by bisection to machine precision. Errors when X ≤ 0 (Eq. 6.16 not real) or F1 → 1
    /// is reached before any root.
    pub fn collisional_fraction_f64(
        &self,
        void_ratio: f64,
        shear_velocity: f64,
        density: f64,
    ) -> Result<f64> {
        let factors = self.f1_factors(void_ratio, shear_velocity, density);
        let eval = |f1: f64| self.f1_eval_with(&factors, f1, density);
        let no_root =
            |reason: String| RheologyError::NoCollisionalFraction { void_ratio, shear_velocity, reason };
        // (F1, G) of the last two grid points, for local-maximum detection.
        let mut prev: Option<(f64, f64)> = None;
        let mut prev2: Option<(f64, f64)> = None;
        let mut best = f64::NEG_INFINITY;
        for f1 in f1_grid() {
            let F1Eval { residual: g, x } = eval(f1);
            if x.is_nan() || x <= 0.0 || !g.is_finite() {
                let found = if best.is_finite() {
                    format!("largest RHS − β1 found: {best:.4e}")
                } else {
                    // X ≤ 0 as F1 → 0 means γ̇d √(ρ/τxz) < I*_cs (β2 → 1, τxz ≈ τf there).
                    "already at the smallest trial F1: γ̇d is below the quasi-static–intermediate \
                     boundary I*_cs"
                        .to_string()
                };
                return Err(no_root(format!(
                    "X = √ρ·γ̇d·τxz − β2·τf·I*·√τxz is not positive from F1 = {f1:.4e} on, before the \
                     right-hand side reaches β1 ({found})"
                )));
            }
            best = best.max(g);
            if g >= 0.0 {
                let lo = prev.map_or(0.0, |p| p.0);
                return Ok(self.bisect(lo, f1, &eval));
            }
            if let (Some((f_a, g_a)), Some((_, g_b))) = (prev2, prev)
                && g_b > g_a
                && g_b > g
            {
                // Local maximum of G in (f_a, f1): search it; a non-negative maximum brackets a root.
                if let Some(f_max) = self.golden_max(f_a, f1, &eval) {
                    return Ok(self.bisect(f_a, f_max, &eval));
                }
            }
            prev2 = prev;
            prev = Some((f1, g));
        }
        Err(no_root(format!(
            "the right-hand side of Eq. 6.16 stays below β1 on (0, 1) (largest RHS − β1 found: {best:.4e})"
        )))
    }

    /// Bisection on a bracket [lo, hi] with G(lo) < 0 ≤ G(hi), to adjacent floating-point numbers.
    fn bisect(&self, mut lo: f64, mut hi: f64, eval: &impl Fn(f64) -> F1Eval<f64>) -> f64 {
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            let g = eval(mid).residual;
            if g.is_finite() && g >= 0.0 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        hi
    }

    /// Golden-section search for the maximum of G on (a, b); returns its location if G ≥ 0 there.
    fn golden_max(&self, mut a: f64, mut b: f64, eval: &impl Fn(f64) -> F1Eval<f64>) -> Option<f64> {
        let r = 0.5 * (5f64.sqrt() - 1.0);
        let g = |f: f64| {
            let ev = eval(f);
            if ev.x > 0.0 && ev.residual.is_finite() { ev.residual } else { f64::NEG_INFINITY }
        };
        let (mut c, mut d) = (b - r * (b - a), a + r * (b - a));
        let (mut gc, mut gd) = (g(c), g(d));
        for _ in 0..80 {
            if gc.max(gd) >= 0.0 {
                return Some(if gc >= 0.0 { c } else { d });
            }
            if gc > gd {
                b = d;
                d = c;
                gd = gc;
                c = b - r * (b - a);
                gc = g(c);
            } else {
                a = c;
                c = d;
                gc = gd;
                d = a + r * (b - a);
                gd = g(d);
            }
        }
        None
    }

    /// Stress coefficients at void ratio e, shear velocity γ̇d (m/s) and density ρ (kg/m³).
    pub fn coefficients<D: Scalar>(
        &self,
        void_ratio: D,
        shear_velocity: D,
        density: f64,
    ) -> Result<StressCoefficients<D>> {
        self.validate()?;
        self.kinetic.check_void_ratio(void_ratio.re())?;
        check_flow_inputs(shear_velocity, density)?;
        let (e, gd) = (void_ratio.re(), shear_velocity.re());
        if e >= self.random_loose_void_ratio {
            // Pure kinetic theory (Sec. 6.3.2); e_cs takes the bound e* of Eq. 6.12b.
            return Ok(StressCoefficients {
                beta1: D::one(),
                beta2: D::zero(),
                beta3: D::one(),
                collisional_fraction: D::one(),
                critical_void_ratio: D::from(self.random_loose_void_ratio),
            });
        }
        let f1_re = self.collisional_fraction_f64(e, gd, density)?;
        let c = self.coefficients_at_root(void_ratio, shear_velocity, density, f1_re);
        Ok(StressCoefficients {
            beta1: finite("beta1", c.beta1, e, gd)?,
            beta2: finite("beta2", c.beta2, e, gd)?,
            beta3: finite("beta3", c.beta3, e, gd)?,
            collisional_fraction: finite("F1", c.collisional_fraction, e, gd)?,
            critical_void_ratio: finite("e_cs", c.critical_void_ratio, e, gd)?,
        })
    }

    /// Stress coefficients at (e, γ̇d, ρ) given the real part `f1_re` of a root of Eq. 6.16 (from
    /// [`Self::collisional_fraction_f64`] or [`Self::collisional_fraction_with_hint`]), with exact
    /// derivatives through the implicit F1 (`num_dual::implicit_derivative` of the same residual).
    /// For e ≥ e* the flow is purely collisional and `f1_re` is ignored (Sec. 6.3.2;
    /// docs/thesis-conventions.md, "Purely collisional states, e ≥ e*").
    ///
    /// No validation and no finiteness checks: for callers (such as the inclined-flow solver) that
    /// validated the model once and check the outputs themselves; [`Self::coefficients`] is the
    /// checked entry point.
    pub fn coefficients_at_root<D: Scalar>(
        &self,
        void_ratio: D,
        shear_velocity: D,
        density: f64,
        f1_re: f64,
    ) -> StressCoefficients<D> {
        if void_ratio.re() >= self.random_loose_void_ratio {
            return StressCoefficients {
                beta1: D::one(),
                beta2: D::zero(),
                beta3: D::one(),
                collisional_fraction: D::one(),
                critical_void_ratio: D::from(self.random_loose_void_ratio),
            };
        }
        let f1: D = implicit_derivative::<_, D, [Dual<D>; 2]>(
            |f1, p: &[Dual<D>; 2]| self.f1_eval(f1, p[0], p[1], density).residual,
            f1_re,
            &[void_ratio, shear_velocity],
        );
        let kt = &self.kinetic;
        let v = solid_fraction(void_ratio);
        let v_star = D::from(self.random_loose_solid_fraction());
        let beta1 = self.beta1(void_ratio, shear_velocity);
        let e_cs = self.critical_void_ratio(f1, v);
        let beta2 = self.beta2(f1, void_ratio, e_cs);
        let x = self.f1_eval(f1, void_ratio, shear_velocity, density).x;
        let (g1, g2, g5) = (kt.g1(v), kt.g2(v), kt.g5(v));
        let g1_c = min_re(kt.g1(v_star), g1);
        let g5_c = min_re(kt.g5(v_star), g5);
        // Eq. 6.17.
        let beta3 = f1.cbrt() * g1_c * g5 * x.powf(2.0 / 3.0)
            / (beta1 * g1 * g2 * g5_c.powf(2.0 / 3.0) * shear_velocity * shear_velocity * density);
        StressCoefficients { beta1, beta2, beta3, collisional_fraction: f1, critical_void_ratio: e_cs }
    }

    /// The smallest root F1 ∈ (0, 1) of Eq. 6.16 at (e, γ̇d) for e < e*, starting from `hint`
    /// (e.g. the root at the same place in the previous Newton iterate of a flow solver).
    ///
    /// Newton's method in y = ln F1 from the hint, accepted only while G' > 0 and X > 0: G(F1) =
    /// RHS − β1 starts at −β1 < 0 and crosses upward at the smallest root (docs/thesis-conventions.md,
    /// "The root of Eq. 6.16 for F1"), so an
    /// iteration that stays where G rises and converges lands on an upward crossing. That is the
    /// smallest root unless an earlier pair of roots lies below it; callers that need the
    /// guarantee verify with [`Self::collisional_fraction_f64`] (the bracketing scan), which is
    /// also the fallback when there is no hint or Newton leaves that region (about 70 µs against
    /// a few µs).
    pub fn collisional_fraction_with_hint(
        &self,
        void_ratio: f64,
        shear_velocity: f64,
        density: f64,
        hint: Option<f64>,
    ) -> Result<f64> {
        if let Some(f1) = hint.and_then(|h| self.newton_from_hint(void_ratio, shear_velocity, density, h)) {
            return Ok(f1);
        }
        self.collisional_fraction_f64(void_ratio, shear_velocity, density)
    }

    /// Newton in ln F1 from `hint`; `None` when it leaves the region where G' > 0 and X > 0, or does
    /// not converge in 40 steps.
    fn newton_from_hint(&self, e: f64, gd: f64, density: f64, hint: f64) -> Option<f64> {
        if !(hint > 0.0 && hint < 1.0) {
            return None;
        }
        let factors = self.f1_factors(Dual64::from(e), Dual64::from(gd), density);
        let mut y = hint.ln();
        for _ in 0..40 {
            let f1 = Dual64::from_re(y.exp()).derivative();
            let ev = self.f1_eval_with(&factors, f1, density);
            let (g, dg_df1) = (ev.residual.re, ev.residual.eps);
            if ev.x.re.is_nan() || ev.x.re <= 0.0 || !g.is_finite() || !dg_df1.is_finite() {
                return None;
            }
            let dg_dy = dg_df1 * f1.re;
            if dg_dy.is_nan() || dg_dy <= 0.0 {
                return None;
            }
            let step = (g / dg_dy).clamp(-1.0, 1.0);
            y -= step;
            if y >= 0.0 {
                return None;
            }
            if step.abs() <= 1e-10 {
                // Quadratic convergence: after a step below 1e-10 the error in ln F1 is at round-off.
                return Some(y.exp());
            }
        }
        None
    }

    /// State at void ratio e, shear velocity γ̇d (m/s) and particle density ρ (kg/m³) (Eq. 6.9,
    /// 6.14).
    pub fn state<D: Scalar>(&self, void_ratio: D, shear_velocity: D, density: f64) -> Result<ModelState<D>> {
        let c = self.coefficients(void_ratio, shear_velocity, density)?;
        let kt = &self.kinetic;
        let v = solid_fraction(void_ratio);
        let t = kt.homogeneous_temperature(v, shear_velocity) * c.beta1;
        assemble_state(kt, &self.critical_state, void_ratio, shear_velocity, density, t, Some(c))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinetic::solid_fraction;
    use crate::presets::preset;
    use crate::state::Regime;
    use crate::{ModelKind, Rheology};
    use approx::assert_relative_eq;
    use num_dual::{Dual64, DualStruct};

    const RHO: f64 = 1095.0;

    fn table_6_3() -> StressCoefficient {
        match preset("table-6.3").unwrap().build(ModelKind::StressCoefficient).unwrap() {
            Rheology::StressCoefficient(m) => m,
            other => panic!("{other:?}"),
        }
    }

    /// Intermediate states of the framework of Fig. 6.7 (e < e* = 0.85).
    const STATES: [(f64, f64); 8] = [
        (0.65, 0.0247),
        (0.7, 0.247),
        (0.72, 1.0),
        (0.75, 0.443),
        (0.8, 2.5),
        (0.82, 10.0),
        (0.84, 0.0247),
        (0.66, 5.0),
    ];

    #[test]
    fn smallest_roots_match_an_independent_fine_scan() {
        // Reference roots from a separate implementation of Eq. 6.16, typed from the thesis:
        // `python3 validation/stress_coefficient_f1_roots.py` (2·10⁵-point scan of (0, 1) at step
        // 5e-6, then bisection to 1e-15; Table 6.3, ρ = 1095 kg/m³), printed to eight decimals,
        // hence a band of 1e-8.
        let m = table_6_3();
        for (e, gd, root) in [
            (0.65, 0.0247, 0.01976274),
            (0.70, 0.0247, 0.00032597),
            (0.75, 0.0247, 0.00064223),
            (0.8, 0.0247, 0.04281961),
        ] {
            let f1 = m.collisional_fraction_f64(e, gd, RHO).unwrap();
            assert!((f1 - root).abs() <= 1e-8, "e = {e}, γ̇d = {gd}: F1 = {f1}, reference {root}");
            let g = m.f1_eval(f1, e, gd, RHO).residual;
            assert!(g.abs() < 1e-9, "residual {g}");
        }
    }

    #[test]
    fn collisional_limit_is_pure_kinetic_theory() {
        // Sec. 6.3.2: e ≥ e* ⇒ F1 = 1, β1 = 1, β2 = 0, β3 = 1 and the stresses of Lun et al.
        let m = table_6_3();
        for &(e, gd) in &[(0.85, 0.3), (0.9, 1.0), (1.2, 10.0)] {
            let s = m.state(e, gd, RHO).unwrap();
            let kt = &m.kinetic;
            let v = solid_fraction(e);
            let t = kt.g2(v) / kt.g5(v) * gd * gd;
            assert_relative_eq!(s.granular_temperature.unwrap(), t, max_relative = 1e-14);
            assert_relative_eq!(s.sigma_z, RHO * kt.g1(v) * t, max_relative = 1e-14);
            assert_relative_eq!(s.tau_xz, RHO * kt.g2(v) * gd * t.sqrt(), max_relative = 1e-14);
            assert_eq!(s.regime, Regime::Collisional);
        }
    }

    #[test]
    fn beta3_identity_of_reading_9_holds_at_solved_states() {
        // β3 = (g1(e*)/g1(e)) √(β1 g2(e) g5(e)/(g2(e*) g5(e*))), from Eq. 6.9d, 6.9f and 6.14
        // with T_c = g2(e*)/g5(e*) (γ̇_c d)²; it must equal Eq. 6.17 at a root of Eq. 6.16.
        let m = table_6_3();
        let kt = &m.kinetic;
        let vs = m.random_loose_solid_fraction();
        for &(e, gd) in &STATES {
            let c = m.coefficients(e, gd, RHO).unwrap();
            let v = solid_fraction(e);
            let identity =
                kt.g1(vs) / kt.g1(v) * (c.beta1 * kt.g2(v) * kt.g5(v) / (kt.g2(vs) * kt.g5(vs))).sqrt();
            assert_relative_eq!(c.beta3, identity, max_relative = 1e-9);
        }
    }

    #[test]
    fn energy_rate_balance_6_13c_holds_at_solved_states() {
        // γ̇d τxz = β2 τ^f(e) γ̇*_cs d + β1 τ^{k/c}(e, γ̇d) γ̇_c d, with γ̇*_cs d = I*_cs √(τxz/ρ)
        // (definition of I*_cs, Sec. 6.3.2) and γ̇_c d from β1 of Eq. 6.9d with
        // T_c = g2(e_c)/g5(e_c) (γ̇_c d)², e_c = e* (Eq. 6.10a).
        let m = table_6_3();
        let kt = &m.kinetic;
        let vs = m.random_loose_solid_fraction();
        for &(e, gd) in &STATES {
            let s = m.state(e, gd, RHO).unwrap();
            let c = s.coefficients.unwrap();
            let v = solid_fraction(e);
            let t = s.granular_temperature.unwrap();
            let tau_f_e = m.critical_state.frictional_shear_stress(e);
            let tau_kc_e = RHO * kt.g2(v) * gd * t.sqrt();
            let gd_cs = m.quasi_static_inertial_number * (s.tau_xz / RHO).sqrt();
            // β1 = F1 g2(e_c) (γ̇_c d) √T_c / (g2(e) γ̇d √T)  ⇒  (γ̇_c d)² = β1 g2 γ̇d √T / (F1 g2c √(g2c/g5c)).
            let (g2c, g5c) = (kt.g2(vs), kt.g5(vs));
            let gd_c = (c.beta1 * kt.g2(v) * gd * t.sqrt()
                / (c.collisional_fraction * g2c * (g2c / g5c).sqrt()))
            .sqrt();
            let lhs = gd * s.tau_xz;
            let rhs = c.beta2 * tau_f_e * gd_cs + c.beta1 * tau_kc_e * gd_c;
            assert_relative_eq!(lhs, rhs, max_relative = 1e-9);
        }
    }

    #[test]
    fn implicit_derivatives_match_finite_differences() {
        let m = table_6_3();
        for &(e, gd) in &STATES {
            let de = m.state(Dual64::from_re(e).derivative(), Dual64::from(gd), RHO).unwrap();
            let dg = m.state(Dual64::from(e), Dual64::from_re(gd).derivative(), RHO).unwrap();
            let f = |e: f64, gd: f64| {
                let s = m.state(e, gd, RHO).unwrap();
                [
                    s.sigma_z,
                    s.tau_xz,
                    s.coefficients.unwrap().collisional_fraction,
                    s.coefficients.unwrap().beta3,
                ]
            };
            let (he, hg) = (1e-7, 1e-7 * gd);
            let (pe, me) = (f(e + he, gd), f(e - he, gd));
            let (pg, mg) = (f(e, gd + hg), f(e, gd - hg));
            let ad_e = [
                de.sigma_z.eps,
                de.tau_xz.eps,
                de.coefficients.unwrap().collisional_fraction.eps,
                de.coefficients.unwrap().beta3.eps,
            ];
            let ad_g = [
                dg.sigma_z.eps,
                dg.tau_xz.eps,
                dg.coefficients.unwrap().collisional_fraction.eps,
                dg.coefficients.unwrap().beta3.eps,
            ];
            for k in 0..4 {
                let fd_e = (pe[k] - me[k]) / (2.0 * he);
                let fd_g = (pg[k] - mg[k]) / (2.0 * hg);
                // Central differences: truncation ~h² f''' and round-off ~1e-16 f/h; 1e-5 relative.
                assert_relative_eq!(ad_e[k], fd_e, max_relative = 1e-5, epsilon = 1e-12);
                assert_relative_eq!(ad_g[k], fd_g, max_relative = 1e-5, epsilon = 1e-12);
            }
            // The dual evaluation takes one Newton step of its own on F1: same value to round-off.
            assert_relative_eq!(de.sigma_z.re(), m.state(e, gd, RHO).unwrap().sigma_z, max_relative = 1e-12);
        }
    }

    #[test]
    fn hinted_root_equals_the_scan() {
        // Hints are the scan's root perturbed by factors 0.5–2 (a Newton step of a flow solver
        // moves states by far less); bad hints fall back to the scan.
        let m = table_6_3();
        let mut checked = 0;
        for &(e, gd) in &STATES {
            let reference = m.collisional_fraction_f64(e, gd, RHO).unwrap();
            for factor in [0.5, 0.9, 1.0, 1.1, 2.0] {
                let hint = (reference * factor).min(0.999);
                let f1 = m.collisional_fraction_with_hint(e, gd, RHO, Some(hint)).unwrap();
                // The same simple root to round-off (bisection to adjacent floats vs Newton).
                assert_relative_eq!(f1, reference, max_relative = 1e-12);
                checked += 1;
            }
            for hint in [f64::NAN, -1.0, 0.0, 1.0, 1e-300] {
                let f1 = m.collisional_fraction_with_hint(e, gd, RHO, Some(hint)).unwrap();
                assert_relative_eq!(f1, reference, max_relative = 1e-12);
            }
        }
        assert_eq!(checked, 5 * STATES.len());
    }

    #[test]
    fn bad_inputs_are_errors_naming_the_quantity() {
        let m = table_6_3();
        let e_min = m.kinetic.min_void_ratio();
        let msg = m.state(e_min, 1.0, RHO).unwrap_err().to_string();
        assert!(msg.contains("void_ratio"), "{msg}");
        assert!(m.state(0.8, 0.0, RHO).unwrap_err().to_string().contains("shear_velocity"));
        assert!(m.state(0.8, 1.0, -1.0).unwrap_err().to_string().contains("density"));
        let bad = StressCoefficient { random_loose_void_ratio: 0.6, ..m };
        let msg = bad.state(0.8, 1.0, RHO).unwrap_err().to_string();
        assert!(msg.contains("random_loose_void_ratio"), "{msg}");
        // A huge I*_cs makes X negative before any root: a clear error, not NaN.
        let no_root = StressCoefficient { quasi_static_inertial_number: 1e3, ..m };
        match no_root.state(0.7, 0.1, RHO) {
            Err(RheologyError::NoCollisionalFraction { reason, .. }) => {
                assert!(reason.contains('X'), "{reason}")
            }
            other => panic!("expected no root, got {other:?}"),
        }
    }

    #[test]
    fn min_of_kinetic_functions_is_the_collisional_state() {
        // Eq. 6.16–6.17 write min(g(e*), g(e)); for e < e* this is g(e_c) = g(e*) (Eq. 6.10a)
        // because g1, g2, g5 increase with v_s on the thesis's range of states.
        let m = table_6_3();
        let kt = &m.kinetic;
        let vs = m.random_loose_solid_fraction();
        let mut v = vs;
        while v < 0.999 * kt.max_solid_fraction {
            assert!(kt.g1(vs) <= kt.g1(v) && kt.g2(vs) <= kt.g2(v) && kt.g5(vs) <= kt.g5(v), "v = {v}");
            v += 0.001;
        }
    }

    #[test]
    fn the_bracketing_grid_rises_strictly_inside_the_open_unit_interval() {
        let grid: Vec<f64> = f1_grid().collect();
        assert!(grid.windows(2).all(|w| w[0] < w[1]));
        assert!(grid[0] > 0.0 && *grid.last().unwrap() < 1.0);
    }

    #[test]
    fn a_root_within_a_thousandth_of_one_is_found_and_has_finite_derivatives() {
        // Found by the property tests: G rises from −3.7e-3 at F1 = 0.99960 to +0.81 at 0.99975.
        // The old grid stepped from 0.995 to F1 = 1 (where G < 0 again) and returned 1 − 1e-9,
        // which is no root; the implicit derivative there was not finite.
        let m = StressCoefficient {
            kinetic: KineticParams { max_solid_fraction: 0.3, restitution: 0.05 },
            critical_state: CriticalStateLine {
                gamma: 0.3,
                lambda: 0.08765897146236724,
                friction: 1.094608484485295,
            },
            random_loose_void_ratio: 2.5185085611699276,
            quasi_static_inertial_number: 1.0458787185036796e-6,
            beta1: Beta1Params { m1: 0.001, m2: 554.6241963030831, m3: 0.0, m4: 0.0, m5: 0.005 },
        };
        let (e, gd) = (2.514994449729867, 1.0);
        let f1 = m.collisional_fraction_f64(e, gd, RHO).unwrap();
        assert!(f1 > 0.9996 && f1 < 0.99975, "F1 = {f1}");
        let below = f1 - 4.0 * f64::EPSILON;
        assert!(m.f1_eval(below, e, gd, RHO).residual < 0.0 && m.f1_eval(f1, e, gd, RHO).residual >= 0.0);
        let de = m.coefficients(Dual64::from(e).derivative(), Dual64::from(gd), RHO).unwrap();
        let dg = m.coefficients(Dual64::from(e), Dual64::from(gd).derivative(), RHO).unwrap();
        for c in [de, dg] {
            for x in [c.beta1, c.beta2, c.beta3, c.collisional_fraction, c.critical_void_ratio] {
                assert!(x.re.is_finite() && x.eps.is_finite(), "{x:?}");
            }
        }
    }
}
