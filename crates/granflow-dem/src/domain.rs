//! The simulation box: bounds, periodicity per axis and the minimum-image convention.

use serde::{Deserialize, Serialize};

use crate::error::DemError;
use crate::vec3::Vec3;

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
    /// Checks hi > lo on every axis.
    pub fn validate(&self) -> Result<(), DemError> {
        for k in 0..3 {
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

    /// Box lengths, m.
    pub fn lengths(&self) -> Vec3 {
        [self.hi[0] - self.lo[0], self.hi[1] - self.lo[1], self.hi[2] - self.lo[2]]
    }

    /// Applies the minimum-image convention to a separation vector on the periodic axes.
    pub fn minimum_image(&self, mut d: Vec3) -> Vec3 {
        let l = self.lengths();
        for k in 0..3 {
            if self.periodic[k] {
                d[k] -= l[k] * (d[k] / l[k]).round();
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
