//! Helpers shared by the integration tests.
#![allow(dead_code)]

use granflow_incline::{InclineProblem, SolveResult, SolverOptions, solve};

/// A thesis case by table number ("6.4", "6.5", "6.6"): `granflow_incline::thesis_case`.
pub fn thesis_case(table: &str) -> InclineProblem {
    granflow_incline::thesis_case(&format!("table-{table}")).expect("thesis case")
}

/// Solves with default options and asserts convergence.
pub fn solved(p: &InclineProblem) -> SolveResult {
    let r = solve(p, &SolverOptions::default(), None).expect("solve");
    assert!(r.report.converged(), "{:?}", r.report);
    r
}
