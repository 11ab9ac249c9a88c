//! The inclined-flow case as a config (the TOML file of `granflow incline`, the dict of the
//! Python package): `[rheology]`, `[geometry]`, `[boundary]` and `[solver]`, every key listed
//! with its unit and range in docs/incline.md.

use std::path::PathBuf;

use granflow_rheology::patch::{ParameterPatch, patched_preset};
use granflow_rheology::{ModelKind, RheologyError};
use serde::{Deserialize, Serialize};

use crate::error::{InclineError, Result};
use crate::problem::{Boundary, FlowModel, Geometry, InclineProblem};
use crate::solver::SolverOptions;

/// An inclined-flow case (the TOML file of `granflow incline`; docs/incline.md lists every key).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InclineConfig {
    /// The model and its parameters.
    pub rheology: RheologyConfig,
    /// Layer and material.
    pub geometry: GeometryConfig,
    /// Base (ignored by μ(I), whose base is no-slip).
    pub boundary: Option<BoundaryConfig>,
    /// Solver settings.
    #[serde(default)]
    pub solver: SolverConfig,
}

/// `[rheology]`: a model, a named parameter set and single parameters replacing the preset's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RheologyConfig {
    /// `stress-coefficient`, `savage1982`, `louge2003` or `mu-i`.
    pub model: ModelKind,
    /// A parameter set of granflow-rheology (`table-6.4`, `table-6.5`, `table-6.6`, …, `jop-2006`).
    pub preset: String,
    /// Single parameters replacing the preset's (`[rheology.params]`, the keys of
    /// [`ParameterPatch`]: `critical_state.gamma`, `beta1.m2`, `mu_i.static_friction`, …).
    #[serde(default)]
    pub params: ParameterPatch,
    /// The flat `[rheology.overrides]` table of earlier versions: refused with a message that
    /// names its replacement.
    #[serde(default, skip_serializing)]
    pub overrides: Option<serde::de::IgnoredAny>,
}

/// `[geometry]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeometryConfig {
    /// θ in degrees, (0, 90).
    pub angle_deg: f64,
    /// h = H/d between the first and last node, > 0.
    pub depth_ratio: f64,
    /// N ≥ 5.
    pub nodes: usize,
    /// d in m, [1e-7, 1].
    pub diameter: f64,
    /// ρ in kg/m³, [1, 1e5].
    pub density: f64,
    /// g in m/s² (default 9.81), [1e-3, 1e3].
    #[serde(default = "default_gravity")]
    pub gravity: f64,
}

fn default_gravity() -> f64 {
    9.81
}

/// `[boundary]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoundaryConfig {
    /// φ in [0, 1].
    pub specularity: f64,
    /// ε_w in (0, 1].
    pub wall_restitution: f64,
    /// δ in degrees, [0, 90).
    pub wall_friction_angle_deg: f64,
}

/// `[solver]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverConfig {
    /// R1 tolerance on max |E| (default 1e-10).
    #[serde(default = "default_tolerance")]
    pub tolerance: f64,
    /// Newton iterations per solve (default 100).
    #[serde(default = "default_max_iterations")]
    pub max_iterations: usize,
    /// Continuation when the direct solve fails (default true).
    #[serde(default = "default_true")]
    pub continuation: bool,
    /// Initial guess CSV (columns Z, v_s, u_hat, T_hat, as in profile.csv), relative to the config.
    pub initial_guess: Option<PathBuf>,
}

fn default_tolerance() -> f64 {
    SolverOptions::default().tolerance
}
fn default_max_iterations() -> usize {
    SolverOptions::default().max_iterations
}
fn default_true() -> bool {
    true
}

impl Default for SolverConfig {
    fn default() -> Self {
        Self {
            tolerance: default_tolerance(),
            max_iterations: default_max_iterations(),
            continuation: true,
            initial_guess: None,
        }
    }
}

impl InclineConfig {
    /// The problem and solver options this config describes; errors name the key.
    pub fn problem(&self) -> Result<(InclineProblem, SolverOptions)> {
        let r = &self.rheology;
        if r.overrides.is_some() {
            return Err(InclineError::Config(
                "rheology.overrides was replaced by [rheology.params], whose keys are those of a \
                 --params file (e.g. critical_state.gamma, critical_state.friction_angle_deg, \
                 beta1.m2, mu_i.static_friction; docs/incline.md)"
                    .into(),
            ));
        }
        let set = patched_preset(&r.preset, &r.params).map_err(|e| match e {
            RheologyError::InvalidPatch { key, reason } if key == "preset" => {
                InclineError::Config(format!("rheology.preset: {reason}"))
            }
            RheologyError::InvalidPatch { key, reason } => {
                InclineError::Config(format!("rheology.params.{key}: {reason}"))
            }
            other => other.into(),
        })?;
        let rheology = set.build(r.model)?;
        let model = FlowModel::try_from(rheology)?;
        let g = &self.geometry;
        let boundary = match (&self.boundary, model.has_temperature()) {
            (Some(b), _) => Boundary {
                specularity: b.specularity,
                wall_restitution: b.wall_restitution,
                wall_friction_angle: b.wall_friction_angle_deg.to_radians(),
            },
            (None, false) => Boundary { specularity: 0.0, wall_restitution: 1.0, wall_friction_angle: 0.0 },
            (None, true) => {
                return Err(InclineError::Config(format!(
                    "[boundary] is required for model `{}`",
                    model.name()
                )));
            }
        };
        let problem = InclineProblem {
            model,
            geometry: Geometry {
                inclination: g.angle_deg.to_radians(),
                depth_ratio: g.depth_ratio,
                nodes: g.nodes,
                diameter: g.diameter,
                density: g.density,
                gravity: g.gravity,
            },
            boundary,
        };
        problem.validate()?;
        let s = &self.solver;
        let options = SolverOptions {
            tolerance: s.tolerance,
            max_iterations: s.max_iterations,
            continuation: s.continuation,
            ..SolverOptions::default()
        };
        Ok((problem, options))
    }
}
