//! Steady fully developed (SFD) inclined granular flow: the boundary-value problem of thesis
//! Sec. 6.4 (Eq. 6.18–6.29), for the stress-coefficient model, Savage (1982), Louge (2003) and μ(I)
//! of `granflow-rheology` ([`FlowModel`]; Savage (1998) is refused: it has no restitution
//! coefficient, hence no dissipation for the energy equation).
//!
//! # Model card
//! - **Problem**: a layer of depth H = h d on a plane inclined at θ, steady and fully developed:
//!   z- and x-momentum (Eq. 6.19a–b) and the fluctuation-energy balance (Eq. 6.19c) with the
//!   stresses of the chosen model ([`FlowModel`]), Johnson's (1987) base conditions (Eq. 6.20:
//!   specularity φ, wall restitution ε_w, wall friction δ) and the free-surface conditions of
//!   Eq. 6.21; dimensionless variables of Eq. 6.22j.
//! - **Discretisation**: exactly App. B's residual (rows, order, scaling, the `if` of the
//!   restriction dû/dZ ≥ 0; see `docs/incline.md` and docs/thesis-conventions.md, "Residual
//!   scaling of App. B"), so that R1 = max|E| (Eq. 6.29a) and R2 (Eq. 6.29b) mean what they mean
//!   in the thesis. N and h are independent (docs/thesis-conventions.md, "Node count and depth
//!   ratio").
//! - **Solver**: automatic initial guess from the local homogeneous states
//!   (docs/thesis-conventions.md, "The automatic initial guess") or a user profile
//!   ([`GuessProfile`]); Newton's method with the exact Jacobian by forward-mode automatic
//!   differentiation (num-dual, through the implicit F1 root of Eq. 6.16), a sparse LU of a banded
//!   augmented system (faer; symbolic factorisation once), a line search that rejects inadmissible
//!   iterates, continuation in φ, h or θ when the direct solve fails ([`ContinuationParameter`]).
//!   How a solve ended is an [`Outcome`]; [`SolveResult::profile`] refuses unconverged results.
//! - **Output**: [`Profile`]: v_s, û, T̂, F1, β1–β3, stresses, q_s and regime at every node, in SI
//!   and dimensionless form, recomputed independently of the scaled residual.
//! - **Caveats**: the stress-coefficient model is discontinuous at e = e*
//!   (docs/thesis-conventions.md, "The β1 switch at e = e*"); several steady solutions can exist
//!   (the guess picks the densest rate-strengthening local state); continuation does not follow
//!   folds. In double precision max|E| cannot go far below ~1e-10 at N ≈ 400 (T̂″ terms of order
//!   T̂/ΔZ²).
//!
//! ```
//! use granflow_incline::{Boundary, FlowModel, Geometry, InclineProblem, SolverOptions, solve};
//! use granflow_rheology::{ModelKind, presets::preset};
//!
//! // Thesis Table 6.5: 4 mm beads on a flat-frictional base, θ = 23°, N = 19, h = 18.
//! let model = FlowModel::try_from(preset("table-6.5").unwrap().build(ModelKind::StressCoefficient).unwrap()).unwrap();
//! let problem = InclineProblem {
//!     model,
//!     geometry: Geometry { inclination: 23f64.to_radians(), depth_ratio: 18.0, nodes: 19, diameter: 0.004, density: 1095.0, gravity: 9.81 },
//!     boundary: Boundary { specularity: 0.2443, wall_restitution: 0.65, wall_friction_angle: 22.5f64.to_radians() },
//! };
//! let result = solve(&problem, &SolverOptions::default(), None).unwrap();
//! assert!(result.report.converged() && result.report.residual_max < 1e-10);
//! let profile = result.profile().unwrap();
//! assert!(profile.slip_velocity_hat() > 0.1 * profile.surface_velocity_hat()); // flat base: large slip
//! ```

pub mod cases;
pub mod compare;
pub mod config;
pub mod error;
mod guess;
mod linear;
pub mod problem;
pub mod profile;
mod residual;
pub mod solve;
pub mod solver;
pub mod summary;

pub use cases::{THESIS_CASES, thesis_case};
pub use compare::{MeasuredProfile, ProfileComparison, compare};
pub use config::InclineConfig;
pub use error::{InclineError, Result};
pub use guess::GuessProfile;
pub use problem::{Boundary, FlowModel, Geometry, InclineProblem};
pub use profile::{Profile, ProfilePoint};
pub use solve::{ContinuationParameter, SolveReport, SolveResult, solve};
pub use solver::{Outcome, SolverOptions};
pub use summary::InclineSummary;

#[cfg(test)]
pub(crate) mod test_cases {
    //! Problems shared by the unit tests.
    use crate::{FlowModel, InclineProblem, cases};
    use granflow_rheology::ModelKind;
    use granflow_rheology::presets::preset;

    /// A thesis case by table number ("6.4", "6.5", "6.6").
    pub fn thesis_case(table: &str) -> InclineProblem {
        cases::thesis_case(&format!("table-{table}")).expect("thesis case")
    }

    /// The Table 6.5 geometry and base with another model and angle.
    pub fn problem(preset_name: &str, kind: ModelKind, theta: f64) -> InclineProblem {
        let mut p = thesis_case("6.5");
        p.model = FlowModel::try_from(preset(preset_name).unwrap().build(kind).unwrap()).unwrap();
        p.geometry.inclination = theta.to_radians();
        p
    }
}
