//! The simulation box: bounds, periodicity per axis and the minimum-image convention.

use serde::{Deserialize, Serialize};

use crate::error::{DemError, check_range};
use crate::vec3::Vec3;

/// Largest |coordinate| of a domain corner, m: 10⁶ m (1000 km) is far beyond any granular
/// set-up (in SI or in LJ units, where boxes are tens of diameters), and keeps the box lengths
/// and every position difference many orders of magnitude inside the f64 range (a mistyped
/// 1e308 would otherwise spread the spheres through a box of 10³⁰⁸ m).
pub const MAX_COORDINATE: f64 = 1e6;

/// An axis-aligned box, periodic along any of x, y, z. Along a non-periodic axis the bounds
/// only describe the region (insertion, output); particles may leave it (walls confine them).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Domain {
    /// Lower corner, m.
    pub lo: Vec3,
    /// Upper corner, m.
    pub hi: Vec3,
    /// Periodicity of x, y, z.
    pub periodic: [bool; 3],
}

impl Domain {
    /// Checks that every corner coordinate is finite with |x| ≤ [`MAX_COORDINATE`], and hi > lo
    /// on every axis.
    pub fn validate(&self) -> Result<(), DemError> {
        for k in 0..3 {
            for (name, x) in [("lo", self.lo[k]), ("hi", self.hi[k])] {
                check_range(&format!("domain.{name}[{k}]"), x, -MAX_COORDINATE, MAX_COORDINATE, false, false)
                    .map_err(|e| with_unit(e, "m (|x| ≤ 10⁶ m)"))?;
            }
            if self.hi[k].partial_cmp(&self.lo[k]) != Some(std::cmp::Ordering::Greater)
                || !self.lo[k].is_finite()
                || !self.hi[k].is_finite()
            {
                return Err(DemError::InvalidSetup(format!(
                    "domain.hi[{k}] = {} must exceed domain.lo[{k}] = {} (both finite)",
                    self.hi[k], self.lo[k]
                )));
            }
        }
        Ok(())
    }

    /// Smallest and largest value of n·x over the box's corners (the box's extent along the
    /// direction `n`), m.
    pub fn extent_along(&self, n: Vec3) -> (f64, f64) {
        let (mut a, mut b) = (f64::INFINITY, f64::NEG_INFINITY);
        for c in 0..8 {
            let x = [0, 1, 2].map(|k| if c & (1 << k) == 0 { self.lo[k] } else { self.hi[k] });
            let p = n[0] * x[0] + n[1] * x[1] + n[2] * x[2];
            a = a.min(p);
            b = b.max(p);
        }
        (a, b)
    }

    /// Box lengths, m.
    pub fn lengths(&self) -> Vec3 {
        [self.hi[0] - self.lo[0], self.hi[1] - self.lo[1], self.hi[2] - self.lo[2]]
    }

    /// Applies the minimum-image convention to a separation vector on the periodic axes.
    pub fn minimum_image(&self, mut d: Vec3) -> Vec3 {
        let l = self.lengths();
        for k in 0..3 {
            if self.periodic[k] {
                let x = d[k] / l[k];
                // Within half a box (nearly always) `round` gives a zero of x's sign: taken
                // directly, the same bits without the library call (a few per cent of a
                // small cell's step, whose loads and measurements call this per sphere).
                let n = if x.abs() < 0.5 { 0.0f64.copysign(x) } else { x.round() };
                d[k] -= l[k] * n;
            }
        }
        d
    }

    /// Wraps a position into the box on the periodic axes.
    pub fn wrap(&self, mut x: Vec3) -> Vec3 {
        let l = self.lengths();
        for k in 0..3 {
            if self.periodic[k] {
                let d = x[k] - self.lo[k];
                // Inside the box (nearly always): rem_euclid would return d itself; skip its
                // fmod call (same bits, a fraction of the cost of a rebuild).
                let mut u = if (0.0..l[k]).contains(&d) { d } else { d.rem_euclid(l[k]) };
                if u >= l[k] {
                    u = 0.0;
                }
                x[k] = self.lo[k] + u;
            }
        }
        x
    }
}

/// Appends a unit note to the expected range of an [`DemError::OutOfRange`].
fn with_unit(e: DemError, unit: &str) -> DemError {
    match e {
        DemError::OutOfRange { field, value, expected } => {
            DemError::OutOfRange { field, value, expected: format!("{expected} {unit}") }
        }
        e => e,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The minimum image equals d − L·round(d/L) bit for bit (the sign of a zero included),
    /// inside half a box, at its edges and beyond.
    #[test]
    fn the_minimum_image_has_the_bits_of_the_rounding_formula() {
        let dom = Domain { lo: [0.0, -1.0, 0.0], hi: [0.28, 2.0, 1.0], periodic: [true, true, false] };
        let l = dom.lengths();
        let mut cases =
            vec![0.0, -0.0, 0.14, -0.14, 0.5 * l[0], -0.5 * l[0], 0.42, -0.43, 1.5, -1.5, 7.3, f64::NAN];
        cases.extend((0..2000).map(|k| (k as f64 - 1000.0) * 3.7e-4));
        for &x in &cases {
            let got = dom.minimum_image([x, x, x]);
            let want = [x - l[0] * (x / l[0]).round(), x - l[1] * (x / l[1]).round(), x];
            for c in 0..3 {
                assert_eq!(
                    got[c].to_bits(),
                    want[c].to_bits(),
                    "d = {x}, axis {c}: {} vs {}",
                    got[c],
                    want[c]
                );
            }
        }
    }
}
