//! The crate's error type: every variant names the offending field, its value and the valid range.

/// Errors of the DEM engine (bad input, impossible set-ups, unreadable files).
#[derive(Debug, thiserror::Error)]
pub enum DemError {
    /// A parameter is outside its valid range.
    #[error("{field} = {} is out of range: {expected}", compact(*value))]
    OutOfRange {
        /// Dotted name of the parameter (e.g. `material.poisson_ratio`).
        field: String,
        /// The rejected value.
        value: f64,
        /// The valid range, in words.
        expected: String,
    },
    /// A set-up that cannot be simulated (e.g. a periodic box shorter than two cut-offs).
    #[error("invalid set-up: {0}")]
    InvalidSetup(String),
    /// Random insertion could not place all particles.
    #[error(
        "random insertion placed only {placed} of {requested} particles after {attempts} attempts; enlarge the region or lower the count"
    )]
    InsertionFailed {
        /// Particles placed.
        placed: usize,
        /// Particles requested.
        requested: usize,
        /// Attempts made.
        attempts: usize,
    },
    /// A file in a supported format could not be parsed.
    #[error("parse error at line {line}: {message}")]
    Parse {
        /// 1-based line number.
        line: usize,
        /// What was wrong.
        message: String,
    },
    /// The run blew up: a non-finite state or a contact overlap far beyond the contact law's
    /// range (the message names the step, the sphere and the likely cause).
    #[error("unstable run: {0}")]
    Unstable(String),
    /// A checkpoint could not be decoded.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
    /// An I/O error while reading or writing a stream.
    #[error("I/O: {0}")]
    Io(#[from] std::io::Error),
}

/// Checks that `value` is finite and inside `[lo, hi]` (with open ends where asked).
pub fn check_range(
    field: &str,
    value: f64,
    lo: f64,
    hi: f64,
    open_lo: bool,
    open_hi: bool,
) -> Result<(), DemError> {
    let ok_lo = if open_lo { value > lo } else { value >= lo };
    let ok_hi = if open_hi { value < hi } else { value <= hi };
    if value.is_finite() && ok_lo && ok_hi {
        Ok(())
    } else {
        Err(DemError::OutOfRange {
            field: field.to_string(),
            value,
            expected: format!(
                "{}{}, {}{}",
                if open_lo { "(" } else { "[" },
                compact(lo),
                compact(hi),
                if open_hi { ")" } else { "]" }
            ),
        })
    }
}

/// A value as written in error messages: plain decimal for ordinary magnitudes, scientific
/// notation (`1e308`, `1e-300`) where plain decimal would print hundreds of digits.
pub fn compact(value: f64) -> String {
    let a = value.abs();
    if value.is_finite() && a != 0.0 && !(1e-6..1e16).contains(&a) {
        format!("{value:e}")
    } else {
        format!("{value}")
    }
}
