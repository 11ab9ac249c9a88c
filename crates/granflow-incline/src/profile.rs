//! A solved profile in dimensionless and SI form, with the stresses, fluxes and regimes at every
//! node.
//!
//! Everything here is recomputed from the nodal unknowns in dimensional form, independently of the
//! scaled residual: the stress coefficients come from the rheology crate's own
//! `StressCoefficient::coefficients` (its bracketing F1 scan), the stresses from Eq. 6.9 with the
//! local granular temperature, the fluctuation-energy flux from Eq. 6.2h, the base conditions from
//! Eq. 6.20. Derivatives use the stencils of Eq. 6.23–6.25 in z (metres). This is what the tests
//! compare against the momentum and energy balances.

use std::f64::consts::PI;

use granflow_rheology::{Regime, StressCoefficients};

use crate::error::{InclineError, Result};
use crate::problem::{FlowModel, InclineProblem};
use crate::residual::Discretisation;

/// One node of a profile. Stresses in Pa, velocities in m/s, temperatures in m²/s², heights in m.
#[derive(Clone, Debug, PartialEq)]
pub struct ProfilePoint {
    /// Z = z/H, dimensionless, in [0, 1].
    pub height_hat: f64,
    /// z, m above the base.
    pub height: f64,
    /// v_s, solid volume fraction.
    pub solid_fraction: f64,
    /// e = (1 − v_s)/v_s, void ratio.
    pub void_ratio: f64,
    /// û = u/(g H sin θ)^{1/2}.
    pub velocity_hat: f64,
    /// u, m/s.
    pub velocity: f64,
    /// T̂ = T/(g d cos θ) (`None` for μ(I)).
    pub temperature_hat: Option<f64>,
    /// T, m²/s² (`None` for μ(I)).
    pub temperature: Option<f64>,
    /// γ̇d = d du/dz, m/s (stencils of Eq. 6.23–6.25).
    pub shear_velocity: f64,
    /// γ̇ = du/dz, 1/s.
    pub shear_rate: f64,
    /// Stress coefficients and F1 (stress-coefficient model: Eq. 6.9, 6.16; additive models:
    /// β = 1 and no F1; μ(I): `None`).
    pub coefficients: Option<StressCoefficients<f64>>,
    /// σz, Pa.
    pub sigma_z: f64,
    /// τxz, Pa.
    pub tau_xz: f64,
    /// β2 σz^f, Pa (`None` for μ(I)).
    pub frictional_normal_stress: Option<f64>,
    /// β3 ρ g1 T, Pa (`None` for μ(I)).
    pub collisional_normal_stress: Option<f64>,
    /// β2 μ_cs σz^f, Pa (`None` for μ(I)).
    pub frictional_shear_stress: Option<f64>,
    /// β1 ρ g2 γ̇d √T, Pa (`None` for μ(I)).
    pub collisional_shear_stress: Option<f64>,
    /// ρ g cos θ ∫_z^H v_s dz (trapezoid) + (π/6) ρ g d cos θ (v_s(H)/v_s^m)^{2/3}: the weight
    /// that σz must carry (Eq. 6.19a, 6.21a), Pa.
    pub overburden: f64,
    /// q_s = −ρ d (g3 √T dT/dz + g4 T^{3/2} dv_s/dz), W/m² (Eq. 6.2h; `None` for μ(I)).
    pub energy_flux: Option<f64>,
    /// I = γ̇d (ρ/σz)^{1/2}.
    pub inertial_number: f64,
    /// Flow regime (rule of `granflow_rheology::Regime`).
    pub regime: Regime,
}

/// A converged (or, for diagnostics, a last-iterate) profile.
#[derive(Clone, Debug, PartialEq)]
pub struct Profile {
    /// Nodes from the base (index 0) to the free surface.
    pub points: Vec<ProfilePoint>,
    /// Shear stress at the base from the wall condition Eq. 6.20a, Pa (`None` for μ(I)).
    pub base_wall_shear_stress: Option<f64>,
    /// −q_s at the base from the wall condition Eq. 6.20b (slip work minus wall dissipation),
    /// W/m² (`None` for μ(I)).
    pub base_wall_energy_flux: Option<f64>,
}

impl Profile {
    /// Builds the profile of `state` (App. B layout: v_s, û, T̂ blocks).
    pub fn from_state(problem: &InclineProblem, state: &[f64]) -> Result<Profile> {
        let disc = Discretisation::new(problem)?;
        let (n, nf) = (disc.n, disc.fields);
        if state.len() != nf * n {
            return Err(InclineError::InitialGuess {
                reason: format!("state has {} values, expected {}", state.len(), nf * n),
            });
        }
        let g = &problem.geometry;
        let (rho, d) = (g.density, g.diameter);
        let depth = problem.depth();
        let cos_t = g.inclination.cos();
        let vscale = problem.velocity_scale();
        let tscale = problem.temperature_scale();
        let vm = problem.model.max_solid_fraction();
        let dzm = problem.node_spacing() * depth;
        let z: Vec<f64> = (0..n).map(|i| problem.node_height(i) * depth).collect();
        let v = &state[..n];
        let u: Vec<f64> = state[n..2 * n].iter().map(|x| x * vscale).collect();
        let t: Option<Vec<f64>> = (nf == 3).then(|| state[2 * n..].iter().map(|x| x * tscale).collect());
        // d/dz on the stencils of Eq. 6.23–6.25 in metres.
        let ddz = |f: &[f64], i: usize| {
            let (nodes, pos) = disc.stencil(i);
            let w = disc.first_derivative_weights(pos);
            let s = problem.node_spacing();
            (0..3).map(|k| f[nodes[k]] * w[k] * s).sum::<f64>() / dzm
        };
        // Overburden by the trapezoid rule from the surface down, plus the surface load.
        let mut overburden = vec![0.0; n];
        overburden[n - 1] = PI / 6.0 * rho * g.gravity * d * cos_t * (v[n - 1] / vm).powf(2.0 / 3.0);
        for i in (0..n - 1).rev() {
            overburden[i] = overburden[i + 1] + rho * g.gravity * cos_t * 0.5 * dzm * (v[i] + v[i + 1]);
        }
        let mut points = Vec::with_capacity(n);
        for i in 0..n {
            let bad = |reason: String| InclineError::InadmissibleNode { node: i, z: z[i] / depth, reason };
            let shear_rate = ddz(&u, i);
            let shear_velocity = shear_rate * d;
            let e = 1.0 / v[i] - 1.0;
            // The kinematics of the node; the stresses follow per model.
            let kinematics = ProfilePoint {
                height_hat: z[i] / depth,
                height: z[i],
                solid_fraction: v[i],
                void_ratio: e,
                velocity_hat: state[n + i],
                velocity: u[i],
                temperature_hat: None,
                temperature: None,
                shear_velocity,
                shear_rate,
                coefficients: None,
                sigma_z: f64::NAN,
                tau_xz: f64::NAN,
                frictional_normal_stress: None,
                collisional_normal_stress: None,
                frictional_shear_stress: None,
                collisional_shear_stress: None,
                overburden: overburden[i],
                energy_flux: None,
                inertial_number: f64::NAN,
                regime: Regime::Intermediate,
            };
            let point = match &problem.model {
                FlowModel::MuI(m) => {
                    let s = m.state(e, shear_velocity, rho).map_err(|x| bad(x.to_string()))?;
                    let i_num = m.inertial_number_for_solid_fraction(v[i]);
                    ProfilePoint {
                        sigma_z: s.sigma_z,
                        tau_xz: s.tau_xz,
                        inertial_number: i_num,
                        regime: Regime::from_inertial_number(i_num),
                        ..kinematics
                    }
                }
                model => {
                    let t = t.as_ref().expect("kinetic model has T");
                    let (kt, csl) = match model {
                        FlowModel::StressCoefficient(m) => (m.kinetic, m.critical_state),
                        FlowModel::Savage1982(m) => (m.kinetic, m.critical_state),
                        FlowModel::Louge2003(m) => (m.kinetic, m.critical_state),
                        FlowModel::MuI(_) => unreachable!(),
                    };
                    let c = match model {
                        FlowModel::StressCoefficient(m) => {
                            m.coefficients(e, shear_velocity, rho).map_err(|x| bad(x.to_string()))?
                        }
                        _ => StressCoefficients {
                            beta1: 1.0,
                            beta2: 1.0,
                            beta3: 1.0,
                            collisional_fraction: f64::NAN,
                            critical_void_ratio: f64::NAN,
                        },
                    };
                    let ti = t[i];
                    let sf = c.beta2 * csl.frictional_normal_stress(e);
                    let sc = c.beta3 * rho * kt.g1(v[i]) * ti;
                    let tf = sf * csl.friction;
                    let tc = c.beta1 * rho * kt.g2(v[i]) * shear_velocity * ti.sqrt();
                    let q = -rho
                        * d
                        * (kt.g3(v[i]) * ti.sqrt() * ddz(t, i) + kt.g4(v[i]) * ti.powf(1.5) * ddz(v, i));
                    let sigma_z = sf + sc;
                    ProfilePoint {
                        temperature_hat: Some(state[2 * n + i]),
                        temperature: Some(ti),
                        coefficients: Some(c),
                        sigma_z,
                        tau_xz: tf + tc,
                        frictional_normal_stress: Some(sf),
                        collisional_normal_stress: Some(sc),
                        frictional_shear_stress: Some(tf),
                        collisional_shear_stress: Some(tc),
                        energy_flux: Some(q),
                        inertial_number: shear_velocity * (rho / sigma_z).sqrt(),
                        regime: Regime::from_collisional_share(sc / sigma_z),
                        ..kinematics
                    }
                }
            };
            points.push(point);
        }
        let (base_wall_shear_stress, base_wall_energy_flux) = match &problem.model {
            FlowModel::MuI(_) => (None, None),
            _ => {
                let p0 = &points[0];
                let c = p0.coefficients.expect("kinetic model");
                let t0 = p0.temperature.expect("kinetic model");
                let b = &problem.boundary;
                let g0 = 1.0 / (1.0 - (v[0] / vm).cbrt());
                let coll =
                    b.specularity * PI * 3f64.sqrt() * rho * v[0] * c.beta1 * t0.sqrt() * u[0].abs() * g0
                        / (6.0 * vm);
                let tau = coll + p0.frictional_normal_stress.expect("kinetic") * b.wall_friction_angle.tan();
                let dissipation =
                    PI * 3f64.sqrt() * rho * v[0] * t0.powf(1.5) * (1.0 - b.wall_restitution.powi(2)) * g0
                        / (4.0 * vm);
                (Some(tau), Some(-coll * u[0].abs() + dissipation))
            }
        };
        Ok(Profile { points, base_wall_shear_stress, base_wall_energy_flux })
    }

    /// û at the base (the dimensionless slip velocity).
    pub fn slip_velocity_hat(&self) -> f64 {
        self.points[0].velocity_hat
    }

    /// û at the free surface.
    pub fn surface_velocity_hat(&self) -> f64 {
        self.points[self.points.len() - 1].velocity_hat
    }

    /// Mass flow rate per unit width ρ ∫_0^H v_s u dz (trapezoid), kg/(m s), for a particle
    /// density ρ given by the problem.
    pub fn mass_flow_rate(&self, density: f64) -> f64 {
        self.points
            .windows(2)
            .map(|w| {
                0.5 * (w[1].height - w[0].height)
                    * (w[0].solid_fraction * w[0].velocity + w[1].solid_fraction * w[1].velocity)
            })
            .sum::<f64>()
            * density
    }
}
