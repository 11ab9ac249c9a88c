//! Errors of the inclined-flow solver: every error names the field, its value and the valid
//! range, or the node and the reason a state is not admissible.
//!
//! How a Newton solve ended (converged, out of iterations, line search failed) is not an error:
//! it is an [`Outcome`](crate::Outcome) in the solver report.

use granflow_rheology::RheologyError;

/// Errors of problem set-up, initial guesses and the evaluation of the discretised equations.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InclineError {
    /// A geometry, boundary or solver parameter is outside its valid range.
    #[error("`{name}` = {value} is outside its valid range {range}")]
    InvalidParameter {
        /// Name as in the config (e.g. `geometry.angle_deg`).
        name: &'static str,
        /// Offending value.
        value: f64,
        /// Valid range in interval notation, with units.
        range: String,
    },
    /// A config is inconsistent (a required table missing, a replaced key used).
    #[error("{0}")]
    Config(String),
    /// The rheology's own parameters are invalid (or the model is not supported here).
    #[error("rheology: {0}")]
    Rheology(#[from] RheologyError),
    /// The chosen model cannot be used for inclined flow.
    #[error("model `{model}` is not supported by the inclined-flow solver: {reason}")]
    UnsupportedModel {
        /// Model name.
        model: String,
        /// Why.
        reason: String,
    },
    /// A state at one node is not admissible (v_s ∉ (0, v_s^m), T̂ ≤ 0, dû/dZ ≤ 0, no F1 root, …).
    #[error("node {node} (Z = {z:.4}): {reason}")]
    InadmissibleNode {
        /// Node index, 0 at the base.
        node: usize,
        /// Dimensionless height Z = z/H of the node.
        z: f64,
        /// What is wrong there.
        reason: String,
    },
    /// No steady fully developed flow exists for these parameters (diagnosed before or after
    /// the solve).
    #[error("no steady fully developed flow: {reason}")]
    NoSteadyFlow {
        /// The diagnostic.
        reason: String,
    },
    /// A user-supplied initial guess has the wrong shape or inadmissible values.
    #[error("initial guess: {reason}")]
    InitialGuess {
        /// What is wrong with it.
        reason: String,
    },
    /// The sparse LU factorisation failed (structurally or numerically singular Jacobian).
    #[error("linear solve failed: {reason}")]
    LinearSolve {
        /// faer's message.
        reason: String,
    },
}

/// Result type of this crate.
pub type Result<T> = std::result::Result<T, InclineError>;

/// x > 0, false for NaN (the guard of every admissibility check).
pub(crate) fn is_positive(x: f64) -> bool {
    x > 0.0
}

/// Checks that `value` is finite and inside the interval from `lo` to `hi`; `closed` says which
/// ends belong to it (low, high). The message writes the interval in the usual notation.
pub(crate) fn check_range(
    name: &'static str,
    value: f64,
    (lo, hi): (f64, f64),
    closed: (bool, bool),
    unit: &str,
) -> Result<()> {
    let lo_ok = if closed.0 { value >= lo } else { value > lo };
    let hi_ok = if closed.1 { value <= hi } else { value < hi };
    if value.is_finite() && lo_ok && hi_ok {
        return Ok(());
    }
    let fmt = |x: f64| {
        if x == f64::INFINITY {
            "∞".to_string()
        } else if x == f64::NEG_INFINITY {
            "-∞".to_string()
        } else {
            format!("{x}")
        }
    };
    let (l, r) = (if closed.0 { "[" } else { "(" }, if closed.1 { "]" } else { ")" });
    let unit = if unit.is_empty() { String::new() } else { format!(" {unit}") };
    Err(InclineError::InvalidParameter {
        name,
        value,
        range: format!("{l}{}, {}{r}{unit}", fmt(lo), fmt(hi)),
    })
}
