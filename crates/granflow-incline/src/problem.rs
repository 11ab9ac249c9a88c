//! The problem: rheology, geometry and boundary parameters of steady fully developed (SFD) flow
//! down an incline (thesis Sec. 6.4.2.1), and the dimensionless scales of Eq. 6.22j.

use granflow_rheology::{Louge2003, MuI, Rheology, Savage1982, StressCoefficient};

use crate::error::{InclineError, Result, check_range};

/// The rheologies the inclined-flow solver accepts, with the shear work that produces
/// fluctuation energy in each (the production term of the energy equation, Eq. 6.19c):
///
/// | model | stresses | production of fluctuation energy |
/// |---|---|---|
/// | [`FlowModel::StressCoefficient`] | β2 σ^f + β3 σ^{k/c}, β2 τ^f + β1 τ^{k/c} (Eq. 6.9) | β1 τ^{k/c} γ̇ (Eq. 6.19c) |
/// | [`FlowModel::Savage1982`] | σ^f + σ^{k/c}, τ^f + τ^{k/c} (coefficients 1) | τ^{k/c} γ̇ (Johnson & Jackson 1987) |
/// | [`FlowModel::Louge2003`] | σ^f + σ^{k/c}, τ^f + τ^{k/c} (coefficients 1) | (τ^f + τ^{k/c}) γ̇ (Louge 2003; thesis Eq. 6.5b) |
/// | [`FlowModel::MuI`] | τ = μ(I) σz, v_s = φ(I) | none: no granular temperature, energy equation dropped |
///
/// In all kinetic models σ^{k/c} = ρ g1 T and τ^{k/c} = ρ g2 γ̇d √T with the *local* granular
/// temperature T (an unknown of the problem), not the homogeneous one of the rheology crate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FlowModel {
    /// The thesis's stress-coefficient model (Sec. 6.3).
    StressCoefficient(StressCoefficient),
    /// Savage (1982) in the manner of Johnson & Jackson (1987).
    Savage1982(Savage1982),
    /// Louge (2003) as evaluated in the thesis (Sec. 6.2.3).
    Louge2003(Louge2003),
    /// μ(I) (Jop, Forterre & Pouliquen 2006) without granular temperature.
    MuI(MuI),
}

impl TryFrom<Rheology> for FlowModel {
    type Error = InclineError;
    fn try_from(r: Rheology) -> Result<Self> {
        match r {
            Rheology::StressCoefficient(m) => Ok(FlowModel::StressCoefficient(m)),
            Rheology::Savage1982(m) => Ok(FlowModel::Savage1982(m)),
            Rheology::Louge2003(m) => Ok(FlowModel::Louge2003(m)),
            Rheology::MuI(m) => Ok(FlowModel::MuI(m)),
            Rheology::Savage1998(_) => Err(InclineError::UnsupportedModel {
                model: "savage1998".into(),
                reason: "it has no restitution coefficient, hence no dissipation and no energy equation \
                         of the Lun et al. form; use savage1982, louge2003, stress-coefficient or mu-i"
                    .into(),
            }),
        }
    }
}

impl FlowModel {
    /// The model's name as in configs.
    pub fn name(&self) -> &'static str {
        match self {
            FlowModel::StressCoefficient(_) => "stress-coefficient",
            FlowModel::Savage1982(_) => "savage1982",
            FlowModel::Louge2003(_) => "louge2003",
            FlowModel::MuI(_) => "mu-i",
        }
    }

    /// Whether the model carries a granular temperature (three unknowns per node) or not (μ(I):
    /// two unknowns per node, v_s and û).
    pub fn has_temperature(&self) -> bool {
        !matches!(self, FlowModel::MuI(_))
    }

    /// v_s^m: the solid fraction at which the model's stresses diverge (kinetic models) or the
    /// dilatancy law's φ_max (μ(I)); it also enters the surface load of Eq. 6.21.
    pub fn max_solid_fraction(&self) -> f64 {
        match self {
            FlowModel::StressCoefficient(m) => m.kinetic.max_solid_fraction,
            FlowModel::Savage1982(m) => m.kinetic.max_solid_fraction,
            FlowModel::Louge2003(m) => m.kinetic.max_solid_fraction,
            FlowModel::MuI(m) => m.max_solid_fraction,
        }
    }

    /// e^m = (1 − v_s^m)/v_s^m: the void ratio below which the model has no state.
    pub fn min_void_ratio(&self) -> f64 {
        1.0 / self.max_solid_fraction() - 1.0
    }

    /// μ_cs = tan φ_cs of the frictional part (kinetic models); μ_s for μ(I).
    pub fn friction(&self) -> f64 {
        match self {
            FlowModel::StressCoefficient(m) => m.critical_state.friction,
            FlowModel::Savage1982(m) => m.critical_state.friction,
            FlowModel::Louge2003(m) => m.critical_state.friction,
            FlowModel::MuI(m) => m.static_friction,
        }
    }

    /// Checks the model's parameters (rheology crate) and that ε < 1 for the kinetic models (with
    /// ε = 1 nothing dissipates fluctuation energy and no steady temperature exists).
    pub fn validate(&self) -> Result<()> {
        let kinetic = match self {
            FlowModel::StressCoefficient(m) => {
                m.validate()?;
                Some(m.kinetic)
            }
            FlowModel::Savage1982(m) => {
                m.validate()?;
                Some(m.kinetic)
            }
            FlowModel::Louge2003(m) => {
                m.validate()?;
                Some(m.kinetic)
            }
            FlowModel::MuI(m) => {
                m.validate()?;
                None
            }
        };
        if let Some(k) = kinetic {
            check_range("rheology.restitution", k.restitution, (0.0, 1.0), (false, false), "")?;
        }
        Ok(())
    }
}

/// Most nodes a profile may have (beyond, the discrete equations cannot be solved to a useful
/// tolerance in double precision; see [`InclineProblem::validate`]).
pub const MAX_NODES: usize = 1000;

/// Range of `geometry.diameter`, m (closed): fine powders (0.1 µm) to boulders (1 m).
pub const GEOMETRY_DIAMETER_RANGE: (f64, f64) = (1e-7, 1.0);
/// Range of `geometry.density`, kg/m³ (closed): aerogel (1) to 4× osmium (10⁵).
pub const GEOMETRY_DENSITY_RANGE: (f64, f64) = (1.0, 1e5);
/// Range of `geometry.gravity`, m/s² (closed): small asteroids (10⁻³) to centrifuges (10³ ≈ 100 g).
pub const GEOMETRY_GRAVITY_RANGE: (f64, f64) = (1e-3, 1e3);

/// Geometry of the layer and the material constants that make the problem dimensional.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Geometry {
    /// θ: inclination of the plane, rad, in (0, π/2).
    pub inclination: f64,
    /// h = H/d: flow depth in particle diameters, measured between the first and the last node
    /// (the thesis's cases use N = H/d nodes and h = N − 1: docs/thesis-conventions.md, "Node count
    /// and depth ratio"), > 0.
    pub depth_ratio: f64,
    /// N: number of nodes, in [5, [`MAX_NODES`]] (the one-sided stencils of Eq. 6.24–6.25 use
    /// three nodes).
    pub nodes: usize,
    /// d: particle diameter, m, in [1e-7, 1].
    pub diameter: f64,
    /// ρ: particle density, kg/m³, in [1, 1e5].
    pub density: f64,
    /// g: acceleration of gravity, m/s², in [1e-3, 1e3].
    pub gravity: f64,
}

/// Wall parameters of the base boundary conditions (Eq. 6.20, Johnson 1987).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Boundary {
    /// φ: specularity coefficient of the base, dimensionless, in [0, 1].
    pub specularity: f64,
    /// ε_w: particle–wall restitution coefficient, dimensionless, in (0, 1].
    pub wall_restitution: f64,
    /// δ: friction angle of the base, rad, in [0, π/2).
    pub wall_friction_angle: f64,
}

/// The boundary-value problem: a model, a geometry and a base.
///
/// μ(I) ignores [`Boundary`]: it has no granular temperature, so the base is no-slip (û = 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InclineProblem {
    /// The rheology.
    pub model: FlowModel,
    /// Layer and material.
    pub geometry: Geometry,
    /// Base.
    pub boundary: Boundary,
}

impl InclineProblem {
    /// Checks every parameter, naming the offending one.
    pub fn validate(&self) -> Result<()> {
        self.model.validate()?;
        let g = &self.geometry;
        check_range(
            "geometry.angle_deg",
            g.inclination.to_degrees(),
            (0.0, 90.0),
            (false, false),
            "degrees",
        )?;
        check_range("geometry.depth_ratio", g.depth_ratio, (0.0, f64::INFINITY), (false, false), "")?;
        // Measured on Table 6.5: N = 1000 converges in 0.4 s; N = 2000 and 4000 stall at the
        // round-off floor of the energy rows (max|E| ≈ 2e-9, which grows as N²) after 45–60 s of
        // continuation. Beyond 1000 nodes a solve cannot be meant.
        check_range("geometry.nodes", g.nodes as f64, (5.0, MAX_NODES as f64), (true, true), "")?;
        // Physical bounds, so that no NaN or overflow reaches the solver (the dimensional
        // scales ρ g d, √(g d) multiply and divide by these): grains from 0.1 µm (fine powders)
        // to 1 m (boulders); densities from 1 kg/m³ (aerogel) to 10⁵ kg/m³ (4× osmium);
        // gravity from 10⁻³ m/s² (small asteroids) to 10³ m/s² (centrifuges, 100 g).
        // (A non-positive value is reported against (0, ∞) first: it is a sign error, not a
        // scale one.)
        let (d, rho, gr) = (GEOMETRY_DIAMETER_RANGE, GEOMETRY_DENSITY_RANGE, GEOMETRY_GRAVITY_RANGE);
        for (name, value, range, unit) in [
            ("geometry.diameter", g.diameter, d, "m"),
            ("geometry.density", g.density, rho, "kg/m³"),
            ("geometry.gravity", g.gravity, gr, "m/s²"),
        ] {
            check_range(name, value, (0.0, f64::INFINITY), (false, false), unit)?;
            check_range(name, value, range, (true, true), unit)?;
        }
        let b = &self.boundary;
        check_range("boundary.specularity", b.specularity, (0.0, 1.0), (true, true), "")?;
        check_range("boundary.wall_restitution", b.wall_restitution, (0.0, 1.0), (false, true), "")?;
        check_range(
            "boundary.wall_friction_angle_deg",
            b.wall_friction_angle.to_degrees(),
            (0.0, 90.0),
            (true, false),
            "degrees",
        )?;
        Ok(())
    }

    /// Number of unknowns per node: 3 (v_s, û, T̂) for kinetic models, 2 (v_s, û) for μ(I).
    pub fn fields(&self) -> usize {
        if self.model.has_temperature() { 3 } else { 2 }
    }

    /// Node spacing ΔZ = 1/(N − 1) (Eq. 6.23).
    pub fn node_spacing(&self) -> f64 {
        1.0 / (self.geometry.nodes as f64 - 1.0)
    }

    /// Z = z/H of node `i` (0 at the base, 1 at the free surface).
    pub fn node_height(&self, i: usize) -> f64 {
        i as f64 * self.node_spacing()
    }

    /// Flow depth H = h d, m.
    pub fn depth(&self) -> f64 {
        self.geometry.depth_ratio * self.geometry.diameter
    }

    /// Stress scale ρ g d cos θ, Pa: σ̂ = σ/(ρ g d cos θ) (Eq. 6.22j).
    pub fn stress_scale(&self) -> f64 {
        let g = &self.geometry;
        g.density * g.gravity * g.diameter * g.inclination.cos()
    }

    /// Temperature scale g d cos θ, m²/s²: T̂ = T/(g d cos θ) (Eq. 6.22j).
    pub fn temperature_scale(&self) -> f64 {
        let g = &self.geometry;
        g.gravity * g.diameter * g.inclination.cos()
    }

    /// Velocity scale (g H sin θ)^{1/2}, m/s: û = u/(g H sin θ)^{1/2} (Eq. 6.22j).
    pub fn velocity_scale(&self) -> f64 {
        let g = &self.geometry;
        (g.gravity * self.depth() * g.inclination.sin()).sqrt()
    }

    /// Shear-velocity scale k_d = (g sin θ/(h d))^{1/2} d, m/s, so that γ̇d = k_d dû/dZ
    /// (App. B, `kd`; from Eq. 6.22j: γ̇ = du/dz = (g H sin θ)^{1/2}/H · dû/dZ).
    pub fn shear_velocity_scale(&self) -> f64 {
        let g = &self.geometry;
        (g.gravity * g.inclination.sin() / (g.depth_ratio * g.diameter)).sqrt() * g.diameter
    }
}
