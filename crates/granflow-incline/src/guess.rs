//! Initial guesses: the automatic local (conduction-free) solution (App. B reads its guess from a
//! file the thesis does not give; docs/thesis-conventions.md, "The automatic initial guess"), and a
//! user-supplied profile interpolated onto the nodes.
//!
//! The automatic guess puts at every node the homogeneous steady simple-shear state of the model
//! (the state of the rheology crate, with its own granular temperature: Eq. 6.14 for the
//! stress-coefficient model, 6.2n for Savage 1982, 6.5b for Louge 2003) whose vertical stress is
//! the trapezoid overburden Ω_i ρ g d cos θ (Eq. 6.22a) and whose friction coefficient τxz/σz is
//! tan θ (Eq. 6.19a–b with τ/σ constant), marching from the free surface down so that the
//! overburden of every node is known from the nodes above it. The velocity follows by the
//! trapezoid rule from dû/dZ = γ̇d/k_d, starting at the base from the slip velocity that
//! satisfies the base condition Eq. 6.22e (no slip for μ(I)).
//!
//! The homogeneous state at one node is found by Newton's method in (e, ln γ̇d) with exact
//! derivatives (dual numbers), started from the state of the node above; at the surface (or when
//! that fails) a scan in γ̇d along the line σz = const brackets the first γ̇d at which τ/σz rises
//! through tan θ: the densest rate-strengthening state (where τ/σz falls with γ̇d, as it does at
//! small γ̇d for Louge 2003, the state is rate-weakening and steady flow there is unstable).

use std::f64::consts::PI;

use granflow_rheology::kinetic::solid_fraction;
use granflow_rheology::{Scalar, StressCoefficient};
use nalgebra::{Const, U1};
use num_dual::{DualNum, DualSVec64};

use crate::error::{InclineError, Result, is_positive};
use crate::problem::FlowModel;
use crate::residual::Discretisation;

/// A homogeneous state: vertical stress, shear stress (Pa) and granular temperature (m²/s²).
struct Homogeneous<D> {
    sigma_z: D,
    tau_xz: D,
    temperature: D,
    f1: Option<f64>,
}

/// Homogeneous steady shear state of a kinetic model at (e, γ̇d).
fn homogeneous<D: Scalar>(
    model: &FlowModel,
    e: D,
    gd: D,
    density: f64,
    hint: Option<f64>,
) -> std::result::Result<Homogeneous<D>, String> {
    match model {
        FlowModel::StressCoefficient(m) => stress_coefficient_state(m, e, gd, density, hint),
        FlowModel::Savage1982(m) => {
            let s = m.state(e, gd, density).map_err(|x| x.to_string())?;
            let temperature = s.granular_temperature.ok_or("no temperature")?;
            Ok(Homogeneous { sigma_z: s.sigma_z, tau_xz: s.tau_xz, temperature, f1: None })
        }
        FlowModel::Louge2003(m) => {
            let s = m.state(e, gd, density).map_err(|x| x.to_string())?;
            let temperature = s.granular_temperature.ok_or("no temperature")?;
            Ok(Homogeneous { sigma_z: s.sigma_z, tau_xz: s.tau_xz, temperature, f1: None })
        }
        FlowModel::MuI(_) => Err("μ(I) has a closed-form guess".into()),
    }
}

/// The stress-coefficient model's homogeneous state (Eq. 6.9, 6.14) with the hinted F1 root.
fn stress_coefficient_state<D: Scalar>(
    m: &StressCoefficient,
    e: D,
    gd: D,
    density: f64,
    hint: Option<f64>,
) -> std::result::Result<Homogeneous<D>, String> {
    m.kinetic.check_void_ratio(e.re()).map_err(|x| x.to_string())?;
    if !is_positive(gd.re()) {
        return Err("γ̇d ≤ 0".into());
    }
    let f1 = if e.re() >= m.random_loose_void_ratio {
        1.0
    } else {
        m.collisional_fraction_with_hint(e.re(), gd.re(), density, hint).map_err(|x| x.to_string())?
    };
    let c = m.coefficients_at_root(e, gd, density, f1);
    let kt = &m.kinetic;
    let v = solid_fraction(e);
    let t = kt.homogeneous_temperature(v, gd) * c.beta1;
    let sf = m.critical_state.frictional_normal_stress(e) * c.beta2;
    let sigma_z = sf + kt.g1(v) * t * density * c.beta3;
    let tau_xz = sf * m.critical_state.friction + kt.g2(v) * gd * t.sqrt() * density * c.beta1;
    if !(sigma_z.re().is_finite() && tau_xz.re().is_finite() && t.re().is_finite()) {
        return Err("non-finite state".into());
    }
    Ok(Homogeneous { sigma_z, tau_xz, temperature: t, f1: Some(f1) })
}

/// A homogeneous state found for one node.
#[derive(Clone, Copy, Debug)]
struct NodeState {
    e: f64,
    gd: f64,
    temperature: f64,
    f1: Option<f64>,
}

/// The overburden a node's state must carry, as a function of its own v_s (through the
/// trapezoid rule and, at the surface, the surface load of Eq. 6.21a), in Pa.
#[derive(Clone, Copy, Debug)]
enum Target {
    /// Ω = base + slope · v_s (interior and base nodes), times the stress scale.
    Linear { base: f64, slope: f64, scale: f64 },
    /// Ω = (π/6)(v_s/v_s^m)^{2/3} (the surface node), times the stress scale.
    Surface { vm: f64, scale: f64 },
}

impl Target {
    fn sigma<D: Scalar>(&self, v: D) -> D {
        match *self {
            Target::Linear { base, slope, scale } => (v * slope + base) * scale,
            Target::Surface { vm, scale } => (v / vm).powf(2.0 / 3.0) * (PI / 6.0 * scale),
        }
    }
}

/// Newton in y = (e, ln γ̇d) on F = (ln σz − ln σ_target(v_s), τ/σz − tan θ).
fn newton_state(
    model: &FlowModel,
    density: f64,
    target: Target,
    friction: f64,
    start: NodeState,
    e_min: f64,
) -> Option<NodeState> {
    let mut y = [start.e, start.gd.ln()];
    let mut hint = start.f1;
    let eval = |y: [f64; 2], hint: Option<f64>| -> Option<([f64; 2], [[f64; 2]; 2], NodeState)> {
        let e = DualSVec64::<2>::from_re(y[0]).derivative(0);
        let gd = DualSVec64::<2>::from_re(y[1].exp()).derivative(1);
        let s = homogeneous(model, e, gd, density, hint).ok()?;
        let f = [s.sigma_z.ln() - target.sigma(solid_fraction(e)).ln(), s.tau_xz / s.sigma_z - friction];
        let mut jac = [[0.0; 2]; 2];
        for (r, fr) in f.iter().enumerate() {
            let d = fr.eps.unwrap_generic(Const::<2>, U1);
            // ∂/∂ln γ̇d = γ̇d ∂/∂γ̇d.
            jac[r] = [d[0], d[1] * gd.re];
        }
        let st = NodeState { e: y[0], gd: gd.re, temperature: s.temperature.re, f1: s.f1 };
        let vals = [f[0].re, f[1].re];
        vals.iter().all(|v| v.is_finite()).then_some((vals, jac, st))
    };
    let (mut f, mut jac, mut st) = eval(y, hint)?;
    for _ in 0..60 {
        let norm = f[0].hypot(f[1]);
        if norm < 1e-12 {
            return Some(st);
        }
        let det = jac[0][0] * jac[1][1] - jac[0][1] * jac[1][0];
        if !is_positive(det.abs()) || !det.is_finite() {
            return None;
        }
        let dy =
            [-(jac[1][1] * f[0] - jac[0][1] * f[1]) / det, -(-jac[1][0] * f[0] + jac[0][0] * f[1]) / det];
        // Limit the step: at most 0.05 in e and a factor e in γ̇d.
        let scale = (0.05 / dy[0].abs()).min(1.0 / dy[1].abs()).min(1.0);
        let mut alpha = scale;
        let mut accepted = None;
        while alpha > 1e-6 {
            let trial = [y[0] + alpha * dy[0], y[1] + alpha * dy[1]];
            if trial[0] > e_min
                && let Some((ft, jt, stt)) = eval(trial, hint)
                && ft[0].hypot(ft[1]) < (1.0 - 1e-4 * alpha) * norm
            {
                accepted = Some((trial, ft, jt, stt));
                break;
            }
            alpha *= 0.5;
        }
        let (ty, tf, tj, tst) = accepted?;
        y = ty;
        f = tf;
        jac = tj;
        st = tst;
        hint = st.f1.or(hint);
    }
    None
}

/// Void ratio at which σz(e, γ̇d) = σ_target at fixed γ̇d, by bisection in e (σz decreases with e).
fn void_ratio_for_stress(
    model: &FlowModel,
    density: f64,
    sigma_target: f64,
    gd: f64,
    e_min: f64,
) -> Option<(f64, Homogeneous<f64>)> {
    let (mut lo, mut hi) = (e_min * (1.0 + 1e-9) + 1e-12, 20.0);
    let mut hint = None;
    let mut last = None;
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        match homogeneous(model, mid, gd, density, hint) {
            Ok(s) => {
                hint = s.f1;
                if s.sigma_z > sigma_target {
                    lo = mid;
                } else {
                    hi = mid;
                }
                last = Some((mid, s));
            }
            // Inadmissible (e.g. no F1 root): treat as too dense for this γ̇d.
            Err(_) => lo = mid,
        }
        if hi - lo < 1e-7 {
            break;
        }
    }
    // A bracket start for Newton, not a solution: 1e-7 in e is plenty.
    last.filter(|(e, s)| (e - lo).abs() < 1e-6 && (s.sigma_z / sigma_target - 1.0).abs() < 1e-2)
}

/// Cold start: scan γ̇d (4 points a decade over [10⁻⁶, 10²] m/s) along σz = σ_target for the first
/// state with τ/σz ≥ tan θ, then Newton from the bracket.
fn scan_state(
    model: &FlowModel,
    density: f64,
    target: Target,
    v_guess: f64,
    friction: f64,
    e_min: f64,
) -> std::result::Result<NodeState, String> {
    let sigma_target = target.sigma(v_guess);
    // The last state with τ/σz < tan θ: a bracket opens at the first upward crossing.
    let mut below: Option<NodeState> = None;
    let (mut mu_min, mut mu_max) = (f64::INFINITY, f64::NEG_INFINITY);
    for k in 0..=32 {
        let gd = 10f64.powf(-6.0 + 0.25 * k as f64);
        let Some((e, s)) = void_ratio_for_stress(model, density, sigma_target, gd, e_min) else {
            continue;
        };
        let mu = s.tau_xz / s.sigma_z;
        mu_min = mu_min.min(mu);
        mu_max = mu_max.max(mu);
        let st = NodeState { e, gd, temperature: s.temperature, f1: s.f1 };
        if mu < friction {
            below = Some(st);
            continue;
        }
        if let Some(start) = below {
            for candidate in [start, st] {
                if let Some(found) = newton_state(model, density, target, friction, candidate, e_min) {
                    return Ok(found);
                }
            }
            return Err(format!(
                "the homogeneous state with τ/σz = tan θ at σz = {sigma_target:.4e} Pa was bracketed near \
                 γ̇d = {gd:.3e} m/s but Newton's method did not converge there"
            ));
        }
    }
    let why = if mu_min >= friction {
        "tan θ is below that range: the layer does not flow"
    } else if mu_max <= friction {
        "tan θ is above that range: the layer accelerates"
    } else {
        "τ/σz never rises through tan θ with increasing γ̇d"
    };
    Err(format!(
        "no homogeneous steady shear state has τ/σz = tan θ = {friction:.5} at σz = {sigma_target:.4e} Pa: \
         the model's friction coefficient spans [{mu_min:.5}, {mu_max:.5}] for γ̇d in [1e-6, 1e2] m/s; {why}"
    ))
}

/// The automatic initial guess (App. B variable layout), and the F1 of every node.
pub(crate) fn automatic_guess(disc: &Discretisation) -> Result<(Vec<f64>, Vec<Option<f64>>)> {
    let p = &disc.problem;
    let g = &p.geometry;
    let n = disc.n;
    let nf = disc.fields;
    let dz = p.node_spacing();
    let h = g.depth_ratio;
    let rho = g.density;
    let tan_t = g.inclination.tan();
    let scale = p.stress_scale();
    let vm = p.model.max_solid_fraction();
    let kd = p.shear_velocity_scale();
    let load = |v: f64| PI / 6.0 * (v / vm).powf(2.0 / 3.0);
    let mut x = vec![0.0; nf * n];
    let mut f1s = vec![None; n];
    let mut du = vec![0.0; n];

    if let FlowModel::MuI(m) = &p.model {
        let i_theta = m.inertial_number_for_friction(tan_t).ok_or_else(|| InclineError::NoSteadyFlow {
            reason: format!(
                "μ(I) has steady flow only for μ_s < tan θ < μ_2, i.e. ({:.4}, {:.4}); tan θ = {tan_t:.4}",
                m.static_friction, m.limit_friction
            ),
        })?;
        if i_theta > 1.0 {
            return Err(InclineError::NoSteadyFlow {
                reason: format!("I_θ = {i_theta:.4} > 1 lies outside the dilatancy law's range (0, 1]"),
            });
        }
        let v = m.solid_fraction_for_inertial_number(i_theta);
        let mut omega = load(v);
        for i in (0..n).rev() {
            if i < n - 1 {
                omega += h * dz * v;
            }
            x[i] = v;
            du[i] = i_theta * (omega * scale / rho).sqrt() / kd;
        }
        x[n] = 0.0;
        for i in 1..n {
            x[n + i] = x[n + i - 1] + 0.5 * dz * (du[i - 1] + du[i]);
        }
        return Ok((x, f1s));
    }

    let e_min = p.model.min_void_ratio();
    let t_scale = p.temperature_scale();
    let mut states: Vec<Option<NodeState>> = vec![None; n];
    let mut above: Option<NodeState> = None;
    for i in (0..n).rev() {
        // Ω_i depends on v_i itself (trapezoid rule, surface load): part of the Newton system.
        let target = if i == n - 1 {
            Target::Surface { vm, scale }
        } else {
            let omega_up = disc_overburden_above(&x[..n], i + 1, h, dz, load);
            Target::Linear { base: omega_up + 0.5 * h * dz * x[i + 1], slope: 0.5 * h * dz, scale }
        };
        let v_guess = above.map_or(0.55_f64.min(0.9 * vm), |s| solid_fraction(s.e));
        let s = above
            .and_then(|s| newton_state(&p.model, rho, target, tan_t, s, e_min))
            .map(Ok)
            .unwrap_or_else(|| scan_state(&p.model, rho, target, v_guess, tan_t, e_min))
            .map_err(|reason| InclineError::NoSteadyFlow {
                reason: format!("automatic initial guess at node {i} (Z = {:.4}): {reason}", i as f64 * dz),
            })?;
        x[i] = solid_fraction(s.e);
        if nf == 3 {
            x[2 * n + i] = s.temperature / t_scale;
        }
        du[i] = s.gd / kd;
        f1s[i] = s.f1;
        states[i] = Some(s);
        above = Some(s);
    }
    // Slip velocity from the base condition (Eq. 6.22e) with τ̂ = tan θ Ω_0.
    let u0 = base_slip(disc, &x, states[0].expect("base state"), tan_t, h);
    x[n] = u0;
    for i in 1..n {
        x[n + i] = x[n + i - 1] + 0.5 * dz * (du[i - 1] + du[i]);
    }
    Ok((x, f1s))
}

/// Ω at node i from the v_s already set above it (nodes i…N−1).
fn disc_overburden_above(v: &[f64], i: usize, h: f64, dz: f64, load: impl Fn(f64) -> f64) -> f64 {
    let n = v.len();
    let mut omega = load(v[n - 1]);
    for k in (i..n - 1).rev() {
        omega += 0.5 * h * dz * (v[k] + v[k + 1]);
    }
    omega
}

/// û(0) from Eq. 6.22e at the base state: (τ̂ − β2 σ̂^f tan δ)/((h tan θ)^{1/2} φ π√3 β1 v_s g0 √T̂/(6 v_s^m)),
/// clamped at 0.
fn base_slip(disc: &Discretisation, x: &[f64], s: NodeState, tan_t: f64, h: f64) -> f64 {
    let p = &disc.problem;
    let n = disc.n;
    let v = x[0];
    let t_hat = x[2 * n];
    let vm = p.model.max_solid_fraction();
    let rho = p.geometry.density;
    let scale = p.stress_scale();
    let (kt, csl) = match &p.model {
        FlowModel::StressCoefficient(m) => (m.kinetic, m.critical_state),
        FlowModel::Savage1982(m) => (m.kinetic, m.critical_state),
        FlowModel::Louge2003(m) => (m.kinetic, m.critical_state),
        FlowModel::MuI(_) => return 0.0,
    };
    let (b1, b2) = match &p.model {
        FlowModel::StressCoefficient(m) => {
            let c = m.coefficients_at_root(s.e, s.gd, rho, s.f1.unwrap_or(1.0));
            (c.beta1, c.beta2)
        }
        _ => (1.0, 1.0),
    };
    let omega0 = disc.overburden(&x[..n])[0];
    let sf = b2 * csl.frictional_normal_stress(s.e) / scale;
    let tau = tan_t * omega0;
    let coef =
        (h * tan_t).sqrt() * PI * 3f64.sqrt() * p.boundary.specularity * b1 * v * kt.g0(v) * t_hat.sqrt()
            / (6.0 * vm);
    let num = tau - sf * p.boundary.wall_friction_angle.tan();
    if coef > 0.0 && num > 0.0 { num / coef } else { 0.0 }
}

/// A user-supplied profile: values at heights Z ∈ [0, 1], interpolated linearly onto the nodes.
#[derive(Clone, Debug, PartialEq)]
pub struct GuessProfile {
    /// Z = z/H of the points, increasing, covering [0, 1].
    pub z: Vec<f64>,
    /// v_s at the points.
    pub solid_fraction: Vec<f64>,
    /// û at the points.
    pub velocity: Vec<f64>,
    /// T̂ at the points (ignored by μ(I); may be empty then).
    pub temperature: Vec<f64>,
}

impl GuessProfile {
    /// The guess on the nodes of `disc` (App. B layout), after checking shape and admissibility.
    pub(crate) fn on_nodes(&self, disc: &Discretisation) -> Result<Vec<f64>> {
        let bad = |reason: String| InclineError::InitialGuess { reason };
        let m = self.z.len();
        if m < 2 {
            return Err(bad(format!("needs at least 2 points, has {m}")));
        }
        let nf = disc.fields;
        if self.solid_fraction.len() != m
            || self.velocity.len() != m
            || (nf == 3 && self.temperature.len() != m)
        {
            return Err(bad("columns Z, v_s, u_hat (and T_hat) must have the same length".into()));
        }
        if self.z.windows(2).any(|w| !is_positive(w[1] - w[0])) {
            return Err(bad("Z must increase strictly".into()));
        }
        let tol = 1e-9;
        if self.z[0] > tol || self.z[m - 1] < 1.0 - tol {
            return Err(bad(format!("Z must cover [0, 1]; it covers [{}, {}]", self.z[0], self.z[m - 1])));
        }
        let vm = disc.problem.model.max_solid_fraction();
        for (k, &v) in self.solid_fraction.iter().enumerate() {
            if !(v > 0.0 && v < vm) {
                return Err(bad(format!("v_s = {v} at Z = {} is outside (0, {vm})", self.z[k])));
            }
        }
        if nf == 3 {
            for (k, &t) in self.temperature.iter().enumerate() {
                if !(t > 0.0 && t.is_finite()) {
                    return Err(bad(format!("T_hat = {t} at Z = {} must be positive", self.z[k])));
                }
            }
        }
        if let Some(k) = self.velocity.iter().position(|u| !u.is_finite()) {
            return Err(bad(format!("u_hat is not finite at Z = {}", self.z[k])));
        }
        let n = disc.n;
        let interp = |col: &[f64], zq: f64| {
            let j = self.z.partition_point(|&z| z <= zq).clamp(1, m - 1);
            let (z0, z1) = (self.z[j - 1], self.z[j]);
            let w = ((zq - z0) / (z1 - z0)).clamp(0.0, 1.0);
            col[j - 1] * (1.0 - w) + col[j] * w
        };
        let mut x = vec![0.0; nf * n];
        for i in 0..n {
            let zq = disc.problem.node_height(i);
            x[i] = interp(&self.solid_fraction, zq);
            x[n + i] = interp(&self.velocity, zq);
            if nf == 3 {
                x[2 * n + i] = interp(&self.temperature, zq);
            }
        }
        Ok(x)
    }
}
