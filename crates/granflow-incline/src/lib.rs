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
