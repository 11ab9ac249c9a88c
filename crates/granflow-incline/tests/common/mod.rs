//! Problems shared by the integration tests: the thesis's cases with the parameters of Tables
//! 6.4–6.6 (model parameters from granflow-rheology's presets, boundary and geometry from the
//! tables) and N = H/d nodes, h = N − 1 (READING.md #5).
#![allow(dead_code)]

use granflow_incline::{Boundary, FlowModel, Geometry, InclineProblem, SolveResult, SolverOptions, solve};
use granflow_rheology::ModelKind;
use granflow_rheology::presets::preset;

/// A thesis case by table number.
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

/// Solves with default options and asserts convergence.
pub fn solved(p: &InclineProblem) -> SolveResult {
    let r = solve(p, &SolverOptions::default(), None).expect("solve");
    assert!(r.report.converged(), "{:?}", r.report);
    r
}
