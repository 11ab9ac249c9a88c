//! Errors of the rheology crate: every error names the quantity, its value and the valid range.

/// Errors from parameter validation and state evaluation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RheologyError {
    /// A model parameter is outside its valid range.
    #[error("parameter `{name}` = {value} is outside its valid range {range}")]
    InvalidParameter {
        /// Parameter name as it appears in configs (e.g. `kinetic.restitution`).
        name: &'static str,
        /// Offending value.
        value: f64,
        /// Valid range in interval notation, with units.
        range: String,
    },
    /// A state variable (void ratio, shear velocity, density, stress) is outside its valid range.
    #[error("`{name}` = {value} is outside its valid range {range}")]
    InvalidState {
        /// Quantity name (e.g. `void_ratio`).
        name: &'static str,
        /// Offending value.
        value: f64,
        /// Valid range in interval notation, with units.
        range: String,
    },
    /// Eq. 6.16 of the thesis has no root for the collisional fraction F1 in (0, 1).
    #[error(
        "no root of Eq. 6.16 for the collisional fraction F1 in (0, 1) at void ratio e = {void_ratio}, \
         shear velocity γ̇d = {shear_velocity} m/s: {reason}"
    )]
    NoCollisionalFraction {
        /// Void ratio of the state.
        void_ratio: f64,
        /// Characteristic shear velocity γ̇d of the state, m/s.
        shear_velocity: f64,
        /// Why no root exists.
        reason: String,
    },
    /// An inverse problem (e.g. the void ratio for a prescribed stress) has no solution.
    #[error("no state with {target}: {reason}")]
    NoState {
        /// What was asked for (e.g. `σz = 1e4 Pa at γ̇d = 1 m/s`).
        target: String,
        /// Why no state exists.
        reason: String,
    },
    /// A result came out non-finite (overflow at an extreme state), or σz underflowed to 0.
    #[error(
        "`{name}` is not a finite positive number (overflow, or underflow to 0) at void ratio \
         e = {void_ratio}, shear velocity γ̇d = {shear_velocity} m/s"
    )]
    NonFinite {
        /// Quantity that overflowed.
        name: &'static str,
        /// Void ratio of the state.
        void_ratio: f64,
        /// Shear velocity of the state, m/s.
        shear_velocity: f64,
    },
    /// A parameter patch cannot be applied to its preset.
    #[error("parameter `{key}`: {reason}")]
    InvalidPatch {
        /// Dotted key of the parameter (e.g. `beta1.m1`).
        key: String,
        /// What is wrong.
        reason: String,
    },
}

/// Result type of this crate.
pub type Result<T> = std::result::Result<T, RheologyError>;

/// Which ends of an interval are open.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Bounds {
    /// (lo, hi)
    Open,
    /// (lo, hi]
    OpenLow,
    /// [lo, hi)
    OpenHigh,
}

fn contains(value: f64, lo: f64, hi: f64, bounds: Bounds) -> bool {
    if !value.is_finite() {
        return false;
    }
    let lo_ok = match bounds {
        Bounds::Open | Bounds::OpenLow => value > lo,
        Bounds::OpenHigh => value >= lo,
    };
    let hi_ok = match bounds {
        Bounds::Open | Bounds::OpenHigh => value < hi,
        Bounds::OpenLow => value <= hi,
    };
    lo_ok && hi_ok
}

pub(crate) fn interval(lo: f64, hi: f64, bounds: Bounds, unit: &str) -> String {
    let (l, r) = match bounds {
        Bounds::Open => ("(", ")"),
        Bounds::OpenLow => ("(", "]"),
        Bounds::OpenHigh => ("[", ")"),
    };
    let fmt = |x: f64| {
        if x.is_infinite() {
            if x > 0.0 { "∞".to_string() } else { "-∞".to_string() }
        } else {
            format!("{x}")
        }
    };
    let unit = if unit.is_empty() { String::new() } else { format!(" {unit}") };
    format!("{l}{}, {}{r}{unit}", fmt(lo), fmt(hi))
}

/// Checks a parameter against an interval.
pub(crate) fn check_param(
    name: &'static str,
    value: f64,
    lo: f64,
    hi: f64,
    bounds: Bounds,
    unit: &str,
) -> Result<()> {
    check(value, lo, hi, bounds, unit, |range| RheologyError::InvalidParameter { name, value, range })
}

/// Checks a state quantity against an interval.
pub(crate) fn check_state(
    name: &'static str,
    value: f64,
    lo: f64,
    hi: f64,
    bounds: Bounds,
    unit: &str,
) -> Result<()> {
    check(value, lo, hi, bounds, unit, |range| RheologyError::InvalidState { name, value, range })
}

/// Checks the maximum solid fraction v_s^m ∈ (0, π/(3√2)] (Lun et al. 1984: at most the densest
/// packing of equal spheres), shared by the models that carry it.
pub(crate) fn check_max_solid_fraction(value: f64) -> Result<()> {
    check_param("max_solid_fraction", value, 0.0, crate::kinetic::DENSEST_PACKING, Bounds::OpenLow, "")
}

fn check(
    value: f64,
    lo: f64,
    hi: f64,
    bounds: Bounds,
    unit: &str,
    error: impl FnOnce(String) -> RheologyError,
) -> Result<()> {
    if contains(value, lo, hi, bounds) { Ok(()) } else { Err(error(interval(lo, hi, bounds, unit))) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interval_checks_and_messages() {
        assert!(check_param("x", 1.0, 0.0, 1.0, Bounds::OpenLow, "").is_ok());
        assert!(check_param("x", 0.0, 0.0, 1.0, Bounds::OpenLow, "").is_err());
        assert!(check_param("x", f64::NAN, 0.0, 1.0, Bounds::OpenLow, "").is_err());
        let e = check_state("void_ratio", 0.5, 0.64, f64::INFINITY, Bounds::Open, "").unwrap_err();
        assert_eq!(e.to_string(), "`void_ratio` = 0.5 is outside its valid range (0.64, ∞)");
        let e = check_param("density", -1.0, 0.0, f64::INFINITY, Bounds::Open, "kg/m³").unwrap_err();
        assert!(e.to_string().contains("(0, ∞) kg/m³"), "{e}");
    }
}
