//! The discretised equations of SFD inclined flow (thesis Eq. 6.22–6.27) exactly as the MATLAB
//! code of App. B writes them: rows, scaling and the `if` of the restriction dû/dZ ≥ 0.
//!
//! # Unknowns and rows
//! Node i = 0 … N−1 sits at Z_i = i ΔZ, ΔZ = 1/(N − 1). Unknowns (App. B `gv`): v_s at every
//! node, then û, then T̂ (μ(I): v_s and û only). Rows per node, in App. B's order: fluctuation
//! energy, z-momentum, x-momentum (μ(I): z-momentum, x-momentum).
//!
//! # Stencils
//! Interior nodes: central differences (Eq. 6.23); base: the three-point forward difference
//! (Eq. 6.24); surface: the three-point backward difference (Eq. 6.25). Integrals: the trapezoid
//! rule (Eq. 6.26). γ̇d at a node is k_d dû/dZ with k_d = (g sin θ d/h)^{1/2} (App. B `kd`).
//!
//! # Rows (σ̂^f = σ^f(e)/(ρ g d cos θ), Ω_i = h ∫_{Z_i}^1 v_s dZ + (π/6)(v_s(1)/v_s^m)^{2/3})
//! - z-momentum, every node (Eq. 6.22a, d, g, divided by h as in App. B):
//!   `(β2 σ̂^f + β3 g1 T̂ − Ω_i)/h`.
//! - x-momentum, interior and surface (Eq. 6.22b, h, unscaled):
//!   `β2 σ̂^f tan φ + β1 g2 (T̂ tan θ/h)^{1/2} dû/dZ − tan θ Ω_i`.
//! - x-momentum, base (Eq. 6.22e divided by tan θ as in App. B):
//!   `β2 σ̂^f tan φ/tan θ + β1 g2 √T̂ dû/dZ/(h tan θ)^{1/2} − (h/tan θ)^{1/2} φ π√3 β1 v_s g0 √T̂ û/(6 v_s^m)
//!   − β2 σ̂^f tan δ/tan θ`.
//! - Restriction dû/dZ ≥ 0 (Sec. 6.4.2.1; docs/thesis-conventions.md, "The restriction
//!   dû/dZ ≥ 0"): where the frictional shear stress alone exceeds the available one (the sum of
//!   the other terms), the x-momentum row is replaced by its collisional term alone
//!   (`β1 g2 (…)^{1/2} dû/dZ`), which drives dû/dZ to 0. The switch compares real parts; it is
//!   continuous (both branches agree at the switch).
//! - energy, interior (Eq. 6.22c with ∂/∂Z expanded by the chain rule as App. B does):
//!   `g3' v' √T̂ T̂' + g3 T̂'²/(2√T̂) + g3 √T̂ T̂'' + P − h² g5 T̂^{3/2} + g4' T̂^{3/2} v'² + (3/2) g4 √T̂ T̂' v'
//!   + g4 T̂^{3/2} v''`, with the production P of the model ([`crate::FlowModel`]):
//!   stress-coefficient `h tan θ β1 g2 √T̂ û'²`; Savage 1982 the same with β1 = 1; Louge 2003
//!   adds the frictional work `h^{3/2} (tan θ)^{1/2} μ_cs σ̂^f û'`.
//! - energy, base (Eq. 6.22f, from Eq. 6.20b): `g3 T̂' + g4 T̂ v' − h (1 − ε_w²) T̂ π√3 v_s g0/(4 v_s^m)
//!   + h² tan θ φ β1 π√3 v_s g0 û²/(6 v_s^m)`.
//! - energy, surface (Eq. 6.22i, q_s = 0): `g3 T̂' + g4 T̂ v'`.
//! - μ(I) (no temperature): z- and x-momentum as above with σ̂z = ρ (γ̇d/I)²/(ρ g d cos θ) and
//!   τ̂ = μ(I) σ̂z (I from v_s by the dilatancy law); the base x-momentum row is the no-slip
//!   condition û = 0.
//!
//! # Jacobian
//! Each node's rows depend on the three stencil nodes' unknowns and on Ω_i; Ω_i is linear in
//! v_s (trapezoid weights) plus the surface load, a function of v_s(1). The rows are evaluated
//! once with `DualSVec64<10>` numbers seeded on the nine stencil unknowns and on Ω_i, giving
//! exact local derivatives (through the F1 root by the implicit-function theorem); the chain rule
//! through Ω_i is applied exactly, either into a dense Jacobian ([`Discretisation::dense_jacobian`])
//! or into a banded augmented system that carries Ω_i as an extra unknown per node
//! ([`Discretisation::augmented_values`]), whose solution is the same Newton step.

use std::f64::consts::PI;

use granflow_rheology::kinetic::KineticParams;
use granflow_rheology::{Scalar, StressCoefficient};
use nalgebra::{Const, U1};
use num_dual::{Dual2_64, Dual64, DualSVec64};

use crate::error::{InclineError, Result, is_positive};
use crate::problem::{FlowModel, InclineProblem};

/// Number of local derivative directions: v_s, û, T̂ at three stencil nodes, and Ω_i.
pub(crate) const NDIR: usize = 10;
/// Index of Ω_i among the local directions.
const DIR_OMEGA: usize = 9;

/// Where a node sits, which selects its stencil and its boundary rows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Position {
    /// Node 0, Z = 0.
    Base,
    /// 0 < Z < 1.
    Interior,
    /// Node N − 1, Z = 1.
    Surface,
}

/// How F1 is found at each node.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum RootMode {
    /// Newton from the previous root at that node, scan as fallback.
    Hinted,
    /// The rheology crate's scan at every node (reference; used to verify a converged profile).
    Scan,
}

/// The unknowns of one node's stencil and its overburden Ω_i.
#[derive(Clone, Copy, Debug)]
pub(crate) struct NodeVars<D> {
    /// v_s at the three stencil nodes.
    pub v: [D; 3],
    /// û at the three stencil nodes.
    pub u: [D; 3],
    /// T̂ at the three stencil nodes (unused by μ(I)).
    pub t: [D; 3],
    /// Ω_i = h ∫_{Z_i}^1 v_s dZ + (π/6)(v_s(1)/v_s^m)^{2/3}.
    pub omega: D,
}

/// Rows of one node and what the evaluation learnt there.
#[derive(Clone, Copy, Debug)]
pub(crate) struct NodeRows<D> {
    /// Residual rows (energy, z, x; μ(I): z, x, unused).
    pub rows: [D; 3],
    /// F1 at the node (stress-coefficient model only).
    pub f1: Option<f64>,
    /// Whether the x-momentum row was replaced by its collisional term (the restriction is active).
    pub restricted: bool,
}

/// Values (and, when asked for, local derivatives) of the whole residual at one iterate.
#[derive(Clone, Debug)]
pub(crate) struct Evaluation {
    /// Residual E in App. B's row order (`fields` rows per node).
    pub residual: Vec<f64>,
    /// F1 per node (stress-coefficient model), the hints for the next evaluation.
    pub f1: Vec<Option<f64>>,
    /// Nodes where the restriction dû/dZ ≥ 0 replaced the x-momentum row.
    pub restricted: Vec<bool>,
    /// ∂E/∂(local direction) per node and row, when the Jacobian was asked for.
    pub local: Option<Vec<[[f64; NDIR]; 3]>>,
    /// d/dv_s(1) of the surface load (π/6)(v_s(1)/v_s^m)^{2/3}.
    pub surface_load_slope: f64,
}

impl Evaluation {
    /// max |E| (Eq. 6.29a).
    pub fn max_abs(&self) -> f64 {
        self.residual.iter().fold(0.0, |m, e| m.max(e.abs()))
    }

    /// Euclidean norm of E.
    pub fn norm(&self) -> f64 {
        self.residual.iter().map(|e| e * e).sum::<f64>().sqrt()
    }
}

/// The discretised problem: constants of Eq. 6.22 precomputed once.
#[derive(Clone, Debug)]
pub(crate) struct Discretisation {
    /// The problem (validated).
    pub problem: InclineProblem,
    /// N.
    pub n: usize,
    /// Unknowns per node (3 or 2).
    pub fields: usize,
    dz: f64,
    h: f64,
    tan_theta: f64,
    tan_delta: f64,
    vm: f64,
    kd: f64,
    stress_scale: f64,
}

/// Kinetic parameters and CSL of an additive or stress-coefficient model.
fn kinetic_parts(model: &FlowModel) -> Option<(KineticParams, granflow_rheology::CriticalStateLine)> {
    match model {
        FlowModel::StressCoefficient(m) => Some((m.kinetic, m.critical_state)),
        FlowModel::Savage1982(m) => Some((m.kinetic, m.critical_state)),
        FlowModel::Louge2003(m) => Some((m.kinetic, m.critical_state)),
        FlowModel::MuI(_) => None,
    }
}

/// A number and its first derivatives with respect to the inputs it was computed from.
#[derive(Clone, Copy, Debug)]
struct Slope<const K: usize> {
    re: f64,
    d: [f64; K],
}

impl<const K: usize> Slope<K> {
    /// Lifts to the scalar type D by the chain rule: re + Σ_k d_k δ_k, where δ_k = x_k − re(x_k)
    /// carries the derivatives of input k (zero real part). Exact to first order, which is all the
    /// Jacobian needs; with D = f64 it is the value.
    fn lift<D: Scalar>(&self, delta: &[D; K]) -> D {
        let mut out = D::from(self.re);
        if D::NDERIV > 0 {
            for (dk, sk) in delta.iter().zip(&self.d) {
                if *sk != 0.0 {
                    out += *dk * *sk;
                }
            }
        }
        out
    }
}

/// The kinetic functions of Eq. 6.2 at v_s with their slopes d/dv_s, and g3' and g4' with
/// theirs (second derivatives by `Dual2_64`), all exact (num-dual).
#[derive(Clone, Copy, Debug)]
struct KineticAt {
    g0: Slope<1>,
    g1: Slope<1>,
    g2: Slope<1>,
    g3: Slope<1>,
    g4: Slope<1>,
    g5: Slope<1>,
    dg3: Slope<1>,
    dg4: Slope<1>,
}

fn kinetic_at(kt: &KineticParams, v: f64) -> KineticAt {
    let d1 = |f: &dyn Fn(Dual64) -> Dual64| {
        let r = f(Dual64::from_re(v).derivative());
        Slope { re: r.re, d: [r.eps] }
    };
    let d2 = |f: &dyn Fn(Dual2_64) -> Dual2_64| {
        let r = f(Dual2_64::from_re(v).derivative());
        (Slope { re: r.re, d: [r.v1] }, Slope { re: r.v1, d: [r.v2] })
    };
    let (g3, dg3) = d2(&|x| kt.g3(x));
    let (g4, dg4) = d2(&|x| kt.g4(x));
    KineticAt {
        g0: d1(&|x| kt.g0(x)),
        g1: d1(&|x| kt.g1(x)),
        g2: d1(&|x| kt.g2(x)),
        g3,
        g4,
        g5: d1(&|x| kt.g5(x)),
        dg3,
        dg4,
    }
}

impl Discretisation {
    /// Precomputes the constants; validates the problem.
    pub fn new(problem: &InclineProblem) -> Result<Self> {
        problem.validate()?;
        let g = &problem.geometry;
        Ok(Self {
            problem: *problem,
            n: g.nodes,
            fields: problem.fields(),
            dz: problem.node_spacing(),
            h: g.depth_ratio,
            tan_theta: g.inclination.tan(),
            tan_delta: problem.boundary.wall_friction_angle.tan(),
            vm: problem.model.max_solid_fraction(),
            kd: problem.shear_velocity_scale(),
            stress_scale: problem.stress_scale(),
        })
    }

    /// Stencil nodes and position of node i.
    pub fn stencil(&self, i: usize) -> ([usize; 3], Position) {
        if i == 0 {
            ([0, 1, 2], Position::Base)
        } else if i == self.n - 1 {
            ([self.n - 3, self.n - 2, self.n - 1], Position::Surface)
        } else {
            ([i - 1, i, i + 1], Position::Interior)
        }
    }

    /// Index of the node itself within its stencil.
    fn centre(pos: Position) -> usize {
        match pos {
            Position::Base => 0,
            Position::Interior => 1,
            Position::Surface => 2,
        }
    }

    /// Weights of d/dZ on the stencil (Eq. 6.23a, 6.24, 6.25).
    pub fn first_derivative_weights(&self, pos: Position) -> [f64; 3] {
        let k = 1.0 / (2.0 * self.dz);
        match pos {
            Position::Base => [-3.0 * k, 4.0 * k, -k],
            Position::Interior => [-k, 0.0, k],
            Position::Surface => [k, -4.0 * k, 3.0 * k],
        }
    }

    /// Surface load (π/6)(v_s(1)/v_s^m)^{2/3}: σ̂z and τ̂xz/tan θ at Z = 1 (Eq. 6.21a–b).
    pub fn surface_load<D: Scalar>(&self, v_top: D) -> D {
        (v_top / self.vm).powf(2.0 / 3.0) * (PI / 6.0)
    }

    /// Ω_i for every node: Ω_{N−1} = surface load, Ω_i = Ω_{i+1} + h ΔZ (v_i + v_{i+1})/2 (Eq. 6.26).
    pub fn overburden(&self, v: &[f64]) -> Vec<f64> {
        let n = self.n;
        let mut omega = vec![0.0; n];
        omega[n - 1] = self.surface_load(v[n - 1]);
        for i in (0..n - 1).rev() {
            omega[i] = omega[i + 1] + self.h * self.dz * 0.5 * (v[i] + v[i + 1]);
        }
        omega
    }

    /// The stencil unknowns of node i as plain numbers.
    fn node_vars_f64(&self, x: &[f64], omega: &[f64], i: usize) -> NodeVars<f64> {
        let (nodes, _) = self.stencil(i);
        let n = self.n;
        let pick = |f: usize| nodes.map(|j| if f < self.fields { x[f * n + j] } else { 1.0 });
        NodeVars { v: pick(0), u: pick(1), t: pick(2), omega: omega[i] }
    }

    /// Rows of node i at the given stencil unknowns.
    pub fn node_rows<D: Scalar>(
        &self,
        i: usize,
        vars: &NodeVars<D>,
        hint: Option<f64>,
        mode: RootMode,
    ) -> Result<NodeRows<D>> {
        let (_, pos) = self.stencil(i);
        let c = Self::centre(pos);
        let z = i as f64 * self.dz;
        let bad = |reason: String| InclineError::InadmissibleNode { node: i, z, reason };
        let w = self.first_derivative_weights(pos);
        let d1 = |a: &[D; 3]| a[0] * w[0] + a[1] * w[1] + a[2] * w[2];
        let (v, u, omega) = (vars.v[c], vars.u[c], vars.omega);
        if !(v.re() > 0.0 && v.re() < self.vm) {
            return Err(bad(format!("solid fraction v_s = {} outside (0, {})", v.re(), self.vm)));
        }
        let du = d1(&vars.u);
        let shear_velocity = du * self.kd;
        let p = &self.problem;
        let (h, tan_t) = (self.h, self.tan_theta);
        let rho = p.geometry.density;

        let Some((kt, csl)) = kinetic_parts(&p.model) else {
            // μ(I): no temperature; σz and τxz from the rheology crate's state at (e, γ̇d).
            let FlowModel::MuI(m) = &p.model else { unreachable!() };
            if !is_positive(shear_velocity.re()) {
                return Err(bad(format!("dû/dZ = {} ≤ 0: μ(I) needs γ̇ > 0", du.re())));
            }
            let e = v.recip() - 1.0;
            let s = m.state(e, shear_velocity, rho).map_err(|err| bad(err.to_string()))?;
            let sig = s.sigma_z / self.stress_scale;
            let tau = s.tau_xz / self.stress_scale;
            let e_z = (sig - omega) / h;
            let e_x = if pos == Position::Base { u } else { tau - omega * tan_t };
            return Ok(NodeRows { rows: [e_z, e_x, D::zero()], f1: None, restricted: false });
        };

        let t = vars.t[c];
        if !is_positive(t.re()) {
            return Err(bad(format!("granular temperature T̂ = {} ≤ 0", t.re())));
        }
        let e = v.recip() - 1.0;
        // Perturbations carrying the derivatives of v_s and γ̇d (zero real parts).
        let dv_in = [v - v.re()];
        let dcoef_in = [e - e.re(), shear_velocity - shear_velocity.re()];
        // Stress coefficients (Eq. 6.9) as functions of (e, γ̇d); 1 for the additive models.
        let (b1, b2, b3, f1) = match &p.model {
            FlowModel::StressCoefficient(m) => {
                let (c, f1) = self
                    .stress_coefficients(m, e.re(), shear_velocity.re(), hint, mode, D::NDERIV > 0)
                    .map_err(bad)?;
                (c[0].lift(&dcoef_in), c[1].lift(&dcoef_in), c[2].lift(&dcoef_in), Some(f1))
            }
            _ => (D::one(), D::one(), D::one(), None),
        };
        let mu = csl.friction;
        let sqrt_t = t.sqrt();
        let k = kinetic_at(&kt, v.re());
        let g0 = k.g0.lift(&dv_in);
        let (g1, g2, g5) = (k.g1.lift(&dv_in), k.g2.lift(&dv_in), k.g5.lift(&dv_in));
        let sf = csl.frictional_normal_stress(e) * b2 / self.stress_scale;
        let e_z = (sf + b3 * g1 * t - omega) / h;

        let bnd = &p.boundary;
        let wall = v * g0 * (PI * 3f64.sqrt() / self.vm);
        let (e_x, restricted) = if pos == Position::Base {
            let fr = sf * (mu / tan_t);
            let coll = b1 * g2 * sqrt_t * du / (h * tan_t).sqrt();
            let avail = wall * b1 * sqrt_t * u * ((h / tan_t).sqrt() * bnd.specularity / 6.0)
                + sf * (self.tan_delta / tan_t);
            if fr.re() <= avail.re() { (fr + coll - avail, false) } else { (coll, true) }
        } else {
            let fr = sf * mu;
            let coll = b1 * g2 * (t * (tan_t / h)).sqrt() * du;
            let avail = omega * tan_t;
            if fr.re() <= avail.re() { (fr + coll - avail, false) } else { (coll, true) }
        };

        let dv = d1(&vars.v);
        let dt = d1(&vars.t);
        let (g3, dg3, g4) = (k.g3.lift(&dv_in), k.dg3.lift(&dv_in), k.g4.lift(&dv_in));
        let e_energy = match pos {
            Position::Base => {
                g3 * dt + g4 * t * dv - wall * t * (h * (1.0 - bnd.wall_restitution.powi(2)) / 4.0)
                    + wall * b1 * u * u * (h * h * tan_t * bnd.specularity / 6.0)
            }
            Position::Surface => g3 * dt + g4 * t * dv,
            Position::Interior => {
                let dz2 = self.dz * self.dz;
                let d2 = |a: &[D; 3]| (a[0] - a[1] * 2.0 + a[2]) / dz2;
                let (d2v, d2t) = (d2(&vars.v), d2(&vars.t));
                let dg4 = k.dg4.lift(&dv_in);
                let t32 = t * sqrt_t;
                let mut production = b1 * g2 * sqrt_t * du * du * (h * tan_t);
                if let FlowModel::Louge2003(_) = p.model {
                    // Frictional shear work τ^f γ̇ made dimensionless like the collisional one.
                    production += sf * mu * du * (h.powf(1.5) * tan_t.sqrt());
                }
                dg3 * dv * sqrt_t * dt + g3 * dt * dt / (sqrt_t * 2.0) + g3 * sqrt_t * d2t + production
                    - g5 * t32 * (h * h)
                    + dg4 * t32 * dv * dv
                    + g4 * sqrt_t * dt * dv * 1.5
                    + g4 * t32 * d2v
            }
        };
        Ok(NodeRows { rows: [e_energy, e_z, e_x], f1, restricted })
    }

    /// β1, β2, β3 of the stress-coefficient model at (e, γ̇d) with their derivatives with respect
    /// to (e, γ̇d) (exact, through the implicit F1) when `slopes`, and F1.
    fn stress_coefficients(
        &self,
        m: &StressCoefficient,
        e: f64,
        shear_velocity: f64,
        hint: Option<f64>,
        mode: RootMode,
        slopes: bool,
    ) -> std::result::Result<([Slope<2>; 3], f64), String> {
        let rho = self.problem.geometry.density;
        if !is_positive(shear_velocity) {
            return Err(format!(
                "γ̇d = {shear_velocity:.4e} m/s ≤ 0: the collisional fraction F1 (Eq. 6.16) is undefined without shear"
            ));
        }
        let f1 = if e >= m.random_loose_void_ratio {
            1.0
        } else {
            let r = match mode {
                RootMode::Hinted => m.collisional_fraction_with_hint(e, shear_velocity, rho, hint),
                RootMode::Scan => m.collisional_fraction_f64(e, shear_velocity, rho),
            };
            r.map_err(|err| err.to_string())?
        };
        let mut out = [Slope { re: 0.0, d: [0.0; 2] }; 3];
        if !slopes {
            let c = m.coefficients_at_root(e, shear_velocity, rho, f1);
            for (k, (name, x)) in [("β1", c.beta1), ("β2", c.beta2), ("β3", c.beta3)].into_iter().enumerate()
            {
                if !x.is_finite() {
                    return Err(format!("{name} is not finite"));
                }
                out[k].re = x;
            }
            return Ok((out, f1));
        }
        let ed = DualSVec64::<2>::from_re(e).derivative(0);
        let gd = DualSVec64::<2>::from_re(shear_velocity).derivative(1);
        let c = m.coefficients_at_root(ed, gd, rho, f1);
        for (k, (name, x)) in [("β1", c.beta1), ("β2", c.beta2), ("β3", c.beta3)].into_iter().enumerate() {
            if !x.re.is_finite() {
                return Err(format!("{name} is not finite"));
            }
            let d = x.eps.unwrap_generic(Const::<2>, U1);
            out[k] = Slope { re: x.re, d: [d[0], d[1]] };
        }
        Ok((out, f1))
    }

    /// Evaluates every row at `x` (App. B layout), with local derivatives when `jacobian`.
    pub fn evaluate(
        &self,
        x: &[f64],
        hints: &[Option<f64>],
        jacobian: bool,
        mode: RootMode,
    ) -> Result<Evaluation> {
        let n = self.n;
        let nf = self.fields;
        let omega = self.overburden(&x[..n]);
        let mut residual = vec![0.0; nf * n];
        let mut f1 = vec![None; n];
        let mut restricted = vec![false; n];
        let mut local = jacobian.then(|| vec![[[0.0; NDIR]; 3]; n]);
        for i in 0..n {
            let vars = self.node_vars_f64(x, &omega, i);
            let hint = hints.get(i).copied().flatten();
            let out = if let Some(local) = local.as_mut() {
                let seed = |val: f64, dir: usize| DualSVec64::<NDIR>::from_re(val).derivative(dir);
                let dvars = NodeVars {
                    v: [seed(vars.v[0], 0), seed(vars.v[1], 1), seed(vars.v[2], 2)],
                    u: [seed(vars.u[0], 3), seed(vars.u[1], 4), seed(vars.u[2], 5)],
                    t: [seed(vars.t[0], 6), seed(vars.t[1], 7), seed(vars.t[2], 8)],
                    omega: seed(vars.omega, DIR_OMEGA),
                };
                let out = self.node_rows(i, &dvars, hint, mode)?;
                for (row, dual) in local[i].iter_mut().zip(&out.rows).take(nf) {
                    let eps = dual.eps.unwrap_generic(Const::<NDIR>, U1);
                    row.copy_from_slice(eps.as_slice());
                }
                NodeRows { rows: out.rows.map(|d| d.re), f1: out.f1, restricted: out.restricted }
            } else {
                self.node_rows(i, &vars, hint, mode)?
            };
            for r in 0..nf {
                let val = out.rows[r];
                if !val.is_finite() {
                    return Err(InclineError::InadmissibleNode {
                        node: i,
                        z: i as f64 * self.dz,
                        reason: format!("residual row {r} is not finite"),
                    });
                }
                residual[nf * i + r] = val;
            }
            f1[i] = out.f1;
            restricted[i] = out.restricted;
        }
        let surface_load_slope = {
            let d = self.surface_load(num_dual::Dual64::from_re(x[n - 1]).derivative());
            d.eps
        };
        Ok(Evaluation { residual, f1, restricted, local, surface_load_slope })
    }

    /// ∂Ω_i/∂v_k (trapezoid weights times h, plus the surface-load slope at k = N − 1).
    fn omega_weight(&self, i: usize, k: usize, surface_load_slope: f64) -> f64 {
        let n = self.n;
        let hw = self.h * self.dz;
        let mut w = 0.0;
        if i < n - 1 && k >= i {
            w += if k == i || k == n - 1 { 0.5 * hw } else { hw };
        }
        if k == n - 1 {
            w += surface_load_slope;
        }
        w
    }

    /// Local direction of field f (0 v_s, 1 û, 2 T̂) at stencil slot k.
    fn dir(f: usize, k: usize) -> usize {
        3 * f + k
    }

    /// Calls `f(column, ∂E_row/∂x_column)` once for every structurally non-zero entry of row
    /// `r` of node `i` of the full Jacobian (columns in App. B's layout): stencil entries plus the
    /// chain rule through Ω_i into every v_s at or above the node.
    fn row_entries(&self, ev: &Evaluation, i: usize, r: usize, mut f: impl FnMut(usize, f64)) {
        let (n, nf) = (self.n, self.fields);
        let row = &ev.local.as_ref().expect("evaluation with Jacobian")[i][r];
        let (nodes, _) = self.stencil(i);
        for fld in 1..nf {
            for k in 0..3 {
                f(fld * n + nodes[k], row[Self::dir(fld, k)]);
            }
        }
        let v_entry = |kk: usize| {
            let stencil: f64 = (0..3).filter(|&k| nodes[k] == kk).map(|k| row[Self::dir(0, k)]).sum();
            stencil + row[DIR_OMEGA] * self.omega_weight(i, kk, ev.surface_load_slope)
        };
        for &kk in nodes.iter().filter(|&&kk| kk < i) {
            f(kk, v_entry(kk));
        }
        if row[DIR_OMEGA] != 0.0 {
            for kk in i..n {
                f(kk, v_entry(kk));
            }
        } else {
            for &kk in nodes.iter().filter(|&&kk| kk >= i) {
                f(kk, v_entry(kk));
            }
        }
    }

    /// The full Jacobian ∂E/∂x (rows and columns in App. B's layout), dense; for tests.
    #[cfg(test)]
    pub fn dense_jacobian(&self, ev: &Evaluation) -> Vec<Vec<f64>> {
        let (n, nf) = (self.n, self.fields);
        let mut jac = vec![vec![0.0; nf * n]; nf * n];
        for i in 0..n {
            for r in 0..nf {
                let row = &mut jac[nf * i + r];
                self.row_entries(ev, i, r, |c, v| row[c] += v);
            }
        }
        jac
    }

    /// R2 of Eq. 6.29b: √Σ (E_m/A_m)², A_m the largest |entry| of row m of the full Jacobian.
    pub fn scaled_residual(&self, ev: &Evaluation) -> f64 {
        let (n, nf) = (self.n, self.fields);
        let mut sum = 0.0;
        for i in 0..n {
            for r in 0..nf {
                let mut a = 0.0f64;
                self.row_entries(ev, i, r, |_, v| a = a.max(v.abs()));
                if a > 0.0 {
                    sum += (ev.residual[nf * i + r] / a).powi(2);
                }
            }
        }
        sum.sqrt()
    }

    /// Round-off floor of max |E| at `x`: max over rows of 4 ε Σ_n |J_mn x_n|, the residual that
    /// representing every unknown to one unit in the last place can leave (first-order estimate).
    pub fn roundoff_floor(&self, ev: &Evaluation, x: &[f64]) -> f64 {
        let (n, nf) = (self.n, self.fields);
        let mut floor = 0.0f64;
        for i in 0..n {
            for r in 0..nf {
                let mut s = 0.0;
                self.row_entries(ev, i, r, |c, v| s += (v * x[c]).abs());
                floor = floor.max(4.0 * f64::EPSILON * s);
            }
        }
        floor
    }

    /// Stride of one node in the augmented system: its unknowns and Ω_i.
    pub fn stride(&self) -> usize {
        self.fields + 1
    }

    /// Sparsity pattern of the augmented Newton system (row, column), in the order in which
    /// [`Discretisation::augmented_values`] writes the values. Unknowns of node j occupy columns
    /// s j + f (f < fields) and Ω_j column s j + fields; rows s i + r are node i's equations and
    /// row s i + fields is Ω_i − Ω_{i+1} − h ΔZ (v_i + v_{i+1})/2 = 0 (Ω_{N−1} − load(v_{N−1}) = 0
    /// at the surface).
    pub fn augmented_pattern(&self) -> Vec<(usize, usize)> {
        let (n, nf, s) = (self.n, self.fields, self.stride());
        let mut pat = Vec::with_capacity(n * (nf * (3 * nf + 1) + 4));
        for i in 0..n {
            let (nodes, _) = self.stencil(i);
            for r in 0..nf {
                for &j in &nodes {
                    for f in 0..nf {
                        pat.push((s * i + r, s * j + f));
                    }
                }
                pat.push((s * i + r, s * i + nf));
            }
            let aux = s * i + nf;
            pat.push((aux, s * i + nf));
            pat.push((aux, s * i));
            if i < n - 1 {
                pat.push((aux, s * (i + 1) + nf));
                pat.push((aux, s * (i + 1)));
            }
        }
        pat
    }

    /// Values of the augmented system at an evaluation, in [`Discretisation::augmented_pattern`]'s order.
    pub fn augmented_values(&self, ev: &Evaluation, out: &mut Vec<f64>) {
        let (n, nf) = (self.n, self.fields);
        let local = ev.local.as_ref().expect("evaluation with Jacobian");
        let half = 0.5 * self.h * self.dz;
        out.clear();
        for (i, loc) in local.iter().enumerate() {
            for row in loc.iter().take(nf) {
                for k in 0..3 {
                    for f in 0..nf {
                        out.push(row[Self::dir(f, k)]);
                    }
                }
                out.push(row[DIR_OMEGA]);
            }
            out.push(1.0);
            if i < n - 1 {
                out.push(-half);
                out.push(-1.0);
                out.push(-half);
            } else {
                out.push(-ev.surface_load_slope);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::guess::automatic_guess;
    use crate::linear::SparseLu;
    use crate::test_cases::{problem, thesis_case};
    use granflow_rheology::ModelKind;

    /// Admissible states near (not at) a solution: the automatic guess, perturbed smoothly.
    fn states(p: &InclineProblem) -> Vec<(Discretisation, Vec<f64>)> {
        let disc = Discretisation::new(p).unwrap();
        let (x, _) = automatic_guess(&disc).unwrap();
        let n = disc.n;
        let mut y = x.clone();
        for i in 0..n {
            let z = i as f64 / (n - 1) as f64;
            y[i] *= 1.0 + 0.002 * (3.0 * z).sin();
            if disc.fields == 3 {
                y[2 * n + i] *= 1.0 + 0.05 * (5.0 * z).cos();
            }
            y[n + i] *= 1.0 + 0.01 * z * z;
        }
        vec![(disc.clone(), x), (disc, y)]
    }

    #[test]
    fn ad_jacobian_equals_central_finite_differences() {
        let cases = [
            thesis_case("6.4"),
            thesis_case("6.6"),
            problem("table-6.5", ModelKind::Savage1982, 24.0),
            problem("table-6.5", ModelKind::Louge2003, 24.0),
            problem("jop-2006", ModelKind::MuI, 25.0),
        ];
        for p in cases {
            for (disc, x) in states(&p) {
                let ev = disc.evaluate(&x, &[], true, RootMode::Scan).unwrap();
                let jac = disc.dense_jacobian(&ev);
                let m = x.len();
                let mut worst: f64 = 0.0;
                for c in 0..m {
                    let h = 1e-6 * x[c].abs().max(1e-3);
                    let mut xp = x.clone();
                    let mut xm = x.clone();
                    xp[c] += h;
                    xm[c] -= h;
                    let ep = disc.evaluate(&xp, &ev.f1, false, RootMode::Scan).unwrap();
                    let em = disc.evaluate(&xm, &ev.f1, false, RootMode::Scan).unwrap();
                    for (r, jrow) in jac.iter().enumerate() {
                        let fd = (ep.residual[r] - em.residual[r]) / (2.0 * h);
                        let ad = jrow[c];
                        // Central differences: truncation ~h² f''' and round-off ~ε|E|/h; relative
                        // to the row's largest entry this is about 2e-9 for these smooth rows.
                        let scale = jrow.iter().fold(0.0f64, |a, b| a.max(b.abs())).max(1e-12);
                        worst = worst.max((fd - ad).abs() / scale);
                    }
                }
                assert!(worst < 1e-7, "{}: worst relative AD−FD difference {worst:.3e}", p.model.name());
            }
        }
    }

    #[test]
    fn augmented_step_equals_the_dense_newton_step() {
        // The banded system carrying Ω_i as unknowns must give exactly the step J δ = −E of the
        // full (dense, with the integral columns) Jacobian, solved here by nalgebra's dense LU.
        for p in [thesis_case("6.4"), problem("jop-2006", ModelKind::MuI, 25.0)] {
            for (disc, x) in states(&p) {
                let ev = disc.evaluate(&x, &[], true, RootMode::Scan).unwrap();
                let (n, nf, s) = (disc.n, disc.fields, disc.stride());
                let jac = disc.dense_jacobian(&ev);
                let m = nf * n;
                let a = nalgebra::DMatrix::from_fn(m, m, |r, c| jac[r][c]);
                let b = nalgebra::DVector::from_fn(m, |r, _| -ev.residual[r]);
                let dense = a.lu().solve(&b).unwrap();
                let mut lu = SparseLu::new(s * n, &disc.augmented_pattern()).unwrap();
                let mut vals = Vec::new();
                disc.augmented_values(&ev, &mut vals);
                lu.factorize(&vals).unwrap();
                let mut rhs = vec![0.0; s * n];
                for i in 0..n {
                    for r in 0..nf {
                        rhs[s * i + r] = -ev.residual[nf * i + r];
                    }
                }
                lu.solve(&mut rhs).unwrap();
                let big = dense.iter().fold(0.0f64, |a, b| a.max(b.abs()));
                for j in 0..n {
                    for f in 0..nf {
                        let d = (rhs[s * j + f] - dense[f * n + j]).abs();
                        // Two LU factorisations of the same system: agreement to round-off times the
                        // condition number (~1e6 here).
                        assert!(
                            d <= 1e-8 * big,
                            "node {j} field {f}: {} vs {}",
                            rhs[s * j + f],
                            dense[f * n + j]
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn rows_reproduce_app_b_at_a_hand_evaluated_node() {
        // Base z-momentum row of App. B: (NfB2 + g1B3·T̂ − π/6 (v_N/v_s^m)^{2/3})/h − Σ trapezoid,
        // recomputed here from the rheology crate's coefficients for the additive Savage (1982)
        // model, where β = 1: (σ^f(e)/(ρ g d cos θ) + g1 T̂ − load)/h − ∫_0^1 v dZ.
        let p = problem("table-6.5", ModelKind::Savage1982, 24.0);
        let disc = Discretisation::new(&p).unwrap();
        let (x, _) = automatic_guess(&disc).unwrap();
        let ev = disc.evaluate(&x, &[], false, RootMode::Scan).unwrap();
        let n = disc.n;
        let FlowModel::Savage1982(m) = p.model else { unreachable!() };
        let v0 = x[0];
        let sigma_f = m.critical_state.frictional_normal_stress(1.0 / v0 - 1.0) / p.stress_scale();
        let load = PI / 6.0 * (x[n - 1] / m.kinetic.max_solid_fraction).powf(2.0 / 3.0);
        let dz = p.node_spacing();
        let integral: f64 = (0..n - 1).map(|k| 0.5 * dz * (x[k] + x[k + 1])).sum();
        let expected = (sigma_f + m.kinetic.g1(v0) * x[2 * n] - load) / p.geometry.depth_ratio - integral;
        approx::assert_relative_eq!(ev.residual[1], expected, max_relative = 1e-12, epsilon = 1e-13);
    }
}
