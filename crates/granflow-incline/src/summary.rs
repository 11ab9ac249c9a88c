//! The summary of one inclined-flow solve (`summary.json` of `granflow incline`, the summary
//! dict of the Python package): convergence, the headline velocities and flow rate.

use serde::Serialize;

use crate::{InclineConfig, Profile, SolveResult};

/// What one solve reports beside its profile.
#[derive(Debug, Clone, Serialize)]
pub struct InclineSummary {
    /// Whether Newton's method met the tolerance (R1 = max|E| < `tolerance`).
    pub converged: bool,
    /// How the solve ended ([`crate::Outcome`] name).
    pub outcome: &'static str,
    /// Newton iterations, all continuation steps together.
    pub iterations: usize,
    /// R1 = max|E| of the last iterate (Eq. 6.29a).
    pub residual_max: f64,
    /// R2 of the last iterate (Eq. 6.29b).
    pub residual_scaled: f64,
    /// Dimensionless slip velocity û at the base (converged only).
    pub slip_velocity_hat: Option<f64>,
    /// Dimensionless surface velocity û at Z = 1 (converged only).
    pub surface_velocity_hat: Option<f64>,
    /// Wall time of the solve, s.
    pub wall_seconds: f64,
    /// The R1 tolerance used.
    pub tolerance: f64,
    /// Model name.
    pub model: &'static str,
    /// Parameter preset name.
    pub preset: String,
    /// Node count N.
    pub nodes: usize,
    /// Depth ratio h = H/d.
    pub depth_ratio: f64,
    /// Inclination θ, degrees.
    pub angle_deg: f64,
    /// Slip velocity, m/s.
    pub slip_velocity_m_per_s: Option<f64>,
    /// Surface velocity, m/s.
    pub surface_velocity_m_per_s: Option<f64>,
    /// Mass flow rate per unit width ρ ∫ v_s u dz, kg/(m s).
    pub mass_flow_rate_kg_per_m_s: Option<f64>,
    /// Solid fraction v_s at the base node.
    pub base_solid_fraction: Option<f64>,
    /// Solid fraction v_s at the surface node.
    pub surface_solid_fraction: Option<f64>,
    /// Largest dimensionless temperature T̂ of the profile.
    pub max_temperature_hat: Option<f64>,
    /// Height Z of that maximum.
    pub max_temperature_height_hat: Option<f64>,
    /// R2 at the first iterate with R1 < 1e-2 (the thesis reports both).
    pub residual_scaled_when_max_below_1e_2: Option<f64>,
    /// R2 at the first iterate with R1 < 1e-3.
    pub residual_scaled_when_max_below_1e_3: Option<f64>,
    /// Continuation steps taken (0: direct solve).
    pub continuation_steps: usize,
    /// The parameter continued in (φ, h or θ), if any.
    pub continuation_parameter: Option<&'static str>,
    /// Whether the initial guess was the automatic one.
    pub automatic_guess: bool,
    /// Nodes where the restriction dû/dZ ≥ 0 of App. B was active.
    pub restricted_nodes: Vec<usize>,
    /// The solver's diagnostic, if any.
    pub message: Option<String>,
    /// Where the config came from (a path, or `python` for a dict).
    pub config: String,
}

impl InclineSummary {
    /// The summary of `result`, solved from `config` with R1 `tolerance` in `wall_seconds`;
    /// `profile` is the converged profile (`None` when the solve failed); `source` says where the
    /// config came from.
    pub fn new(
        config: &InclineConfig,
        result: &SolveResult,
        profile: Option<&Profile>,
        tolerance: f64,
        wall_seconds: f64,
        source: String,
    ) -> Self {
        let problem = &result.problem;
        let report = &result.report;
        let g = &problem.geometry;
        let vscale = problem.velocity_scale();
        let max_t = profile.and_then(|p| {
            p.points
                .iter()
                .filter_map(|q| q.temperature_hat.map(|t| (t, q.height_hat)))
                .max_by(|a, b| a.0.total_cmp(&b.0))
        });
        InclineSummary {
            converged: report.converged(),
            outcome: report.outcome.as_str(),
            iterations: report.iterations,
            residual_max: report.residual_max,
            residual_scaled: report.residual_scaled,
            slip_velocity_hat: profile.map(Profile::slip_velocity_hat),
            surface_velocity_hat: profile.map(Profile::surface_velocity_hat),
            wall_seconds,
            tolerance,
            model: problem.model.name(),
            preset: config.rheology.preset.clone(),
            nodes: g.nodes,
            depth_ratio: g.depth_ratio,
            angle_deg: g.inclination.to_degrees(),
            slip_velocity_m_per_s: profile.map(|p| p.slip_velocity_hat() * vscale),
            surface_velocity_m_per_s: profile.map(|p| p.surface_velocity_hat() * vscale),
            mass_flow_rate_kg_per_m_s: profile.map(|p| p.mass_flow_rate(g.density)),
            base_solid_fraction: profile.map(|p| p.points[0].solid_fraction),
            surface_solid_fraction: profile.map(|p| p.points[p.points.len() - 1].solid_fraction),
            max_temperature_hat: max_t.map(|m| m.0),
            max_temperature_height_hat: max_t.map(|m| m.1),
            residual_scaled_when_max_below_1e_2: report.scaled_residual_when_max_below(1e-2),
            residual_scaled_when_max_below_1e_3: report.scaled_residual_when_max_below(1e-3),
            continuation_steps: report.continuation_steps,
            continuation_parameter: report.continuation_parameter,
            automatic_guess: report.automatic_guess,
            restricted_nodes: report.restricted_nodes.clone(),
            message: report.message.clone(),
            config: source,
        }
    }
}
