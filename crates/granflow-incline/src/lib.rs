//! Steady fully developed (SFD) inclined granular flow: the boundary-value problem of thesis
//! Sec. 6.4 (Eq. 6.18–6.29), for any rheology of `granflow-rheology`.

mod coefficients;
pub mod error;
mod guess;
mod linear;
pub mod problem;
pub mod profile;
mod residual;
pub mod solve;
pub mod solver;

pub use error::{InclineError, Result};
pub use guess::GuessProfile;
pub use problem::{Boundary, FlowModel, Geometry, InclineProblem};
pub use profile::{Profile, ProfilePoint};
pub use solve::{ContinuationParameter, SolveReport, SolveResult, solve};
pub use solver::{Outcome, SolverOptions};

#[cfg(test)]
pub(crate) mod test_cases {
    //! Problems shared by the unit tests.
    use crate::{Boundary, FlowModel, Geometry, InclineProblem};
    use granflow_rheology::ModelKind;
    use granflow_rheology::presets::preset;

    /// A thesis case (Tables 6.4–6.6) with N = H/d nodes and h = N − 1.
    // Table 6.4 prints the specularity 0.7854 (π/4 to four digits); the printed value is used.
    #[allow(clippy::approx_constant)]
    pub fn thesis_case(table: &str) -> InclineProblem {
        let (name, eps, phi, spec, theta, n, d, rho) = match table {
            "6.4" => ("table-6.4", 0.6, 24.5, 0.7854, 26.0, 40, 0.001, 2500.0),
            "6.5" => ("table-6.5", 0.65, 22.5, 0.2443, 23.0, 19, 0.004, 1095.0),
            "6.6" => ("table-6.6", 0.7, 22.5, 0.2443, 23.0, 27, 0.04, 1095.0),
            other => panic!("{other}"),
        };
        let model =
            FlowModel::try_from(preset(name).unwrap().build(ModelKind::StressCoefficient).unwrap()).unwrap();
        InclineProblem {
            model,
            geometry: Geometry {
                inclination: f64::to_radians(theta),
                depth_ratio: (n - 1) as f64,
                nodes: n,
                diameter: d,
                density: rho,
                gravity: 9.81,
            },
            boundary: Boundary {
                specularity: spec,
                wall_restitution: eps,
                wall_friction_angle: f64::to_radians(phi),
            },
        }
    }

    /// The Table 6.5 geometry and base with another model and angle.
    pub fn problem(preset_name: &str, kind: ModelKind, theta: f64) -> InclineProblem {
        let mut p = thesis_case("6.5");
        p.model = FlowModel::try_from(preset(preset_name).unwrap().build(kind).unwrap()).unwrap();
        p.geometry.inclination = theta.to_radians();
        p
    }
}
