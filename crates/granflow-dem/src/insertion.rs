//! Random non-overlapping insertion of polydisperse spheres (random sequential addition).
//!
//! Spheres are placed largest first at uniformly random centres inside a region (fully inside
//! along open axes; anywhere along periodic axes, overlaps checked through the boundary), each
//! trial rejected if it overlaps an already placed sphere. A cell hash of the placed spheres
//! makes each trial O(1). The result depends only on the seed.

use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

use crate::domain::Domain;
use crate::error::{DemError, check_range};
use crate::vec3::{Vec3, norm2, sub};

/// Most spheres one insertion may place.
pub const MAX_INSERTED: usize = 50_000_000;

/// The densest packing fraction of equal spheres, π/√18 (Kepler; Hales 2005): more solids
/// than this in a region cannot fit.
pub const MAX_PACKING_FRACTION: f64 = 0.7405;

/// A size class: `count` spheres of diameter `diameter` (m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SizeClass {
    /// Diameter, m (> 0).
    pub diameter: f64,
    /// Number of spheres.
    pub count: usize,
}

/// A placed sphere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placed {
    /// Centre, m.
    pub position: Vec3,
    /// Radius, m.
    pub radius: f64,
}

/// Places the spheres of `classes` in the region [`lo`, `hi`] of `domain` without overlap.
/// `gap` (m, ≥ 0) is a minimum surface separation. Fails with
/// [`DemError::InsertionFailed`] after `max_attempts` rejected trials in a row.
pub fn random_packing(
    domain: &Domain,
    lo: Vec3,
    hi: Vec3,
    classes: &[SizeClass],
    gap: f64,
    seed: u64,
    max_attempts: usize,
) -> Result<Vec<Placed>, DemError> {
    check_range("insertion.gap", gap, 0.0, f64::INFINITY, false, true)?;
    // Bounds checked before anything is allocated: the count, then the solids volume against
    // the region's (a count that cannot fit would otherwise allocate first and fail later).
    let mut total: usize = 0;
    let mut solids = 0.0;
    for (k, c) in classes.iter().enumerate() {
        check_range(&format!("insertion.classes[{k}].diameter"), c.diameter, 0.0, f64::INFINITY, true, true)?;
        total = total.saturating_add(c.count);
        solids += c.count as f64 * std::f64::consts::PI / 6.0 * c.diameter.powi(3);
    }
    if total > MAX_INSERTED {
        return Err(DemError::InvalidSetup(format!(
            "insertion.classes: {total} spheres requested, more than the {MAX_INSERTED} one insertion may place"
        )));
    }
    let region: f64 = (0..3).map(|k| hi[k] - lo[k]).product();
    if region.is_finite() && solids > MAX_PACKING_FRACTION * region {
        return Err(DemError::InvalidSetup(format!(
            "insertion.classes: the spheres' volume {solids:.4e} m³ is more than {MAX_PACKING_FRACTION} of the \
             region's {region:.4e} m³ (the densest packing of spheres): they cannot fit"
        )));
    }
    let mut radii = Vec::with_capacity(total);
    for c in classes {
        radii.extend(std::iter::repeat_n(0.5 * c.diameter, c.count));
    }
    radii.sort_by(|a, b| b.total_cmp(a));
    let requested = radii.len();
    if requested == 0 {
        return Ok(Vec::new());
    }
    let rmax = radii[0];
    let cell = 2.0 * rmax + gap;
    let len = sub(hi, lo);
    let mut n = [1usize; 3];
    for k in 0..3 {
        if len[k].is_nan() || len[k] <= 0.0 {
            return Err(DemError::InvalidSetup(format!("insertion region: hi[{k}] must exceed lo[{k}]")));
        }
        n[k] = ((len[k] / cell).floor().min(1e9) as usize).max(1);
    }
    // Cells larger than `cell` keep the search exact (the 27 neighbours still cover every sphere
    // within reach), so a huge region is binned coarser instead of allocating a cell per
    // sphere-size of its extent.
    let max_cells = 8 * requested + 4096;
    while n[0].saturating_mul(n[1]).saturating_mul(n[2]) > max_cells {
        let k = (0..3).max_by_key(|&k| n[k]).expect("three axes");
        n[k] = n[k].div_ceil(2);
    }
    let periodic = [0, 1, 2].map(|k| domain.periodic[k] && lo[k] == domain.lo[k] && hi[k] == domain.hi[k]);
    let mut cells: Vec<Vec<u32>> = vec![Vec::new(); n[0] * n[1] * n[2]];
    let cell_of = |x: &Vec3| -> [usize; 3] {
        let mut c = [0usize; 3];
        for k in 0..3 {
            c[k] = (((x[k] - lo[k]) / len[k] * n[k] as f64).floor().max(0.0) as usize).min(n[k] - 1);
        }
        c
    };
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut placed: Vec<Placed> = Vec::with_capacity(requested);
    for &r in &radii {
        let mut ok = false;
        for _ in 0..max_attempts {
            let mut x = [0.0; 3];
            for k in 0..3 {
                let (a, b) = if periodic[k] { (lo[k], hi[k]) } else { (lo[k] + r, hi[k] - r) };
                if b < a {
                    return Err(DemError::InvalidSetup(format!(
                        "insertion region is thinner than a sphere of diameter {} along axis {k}",
                        2.0 * r
                    )));
                }
                x[k] = a + (b - a) * rng.random::<f64>();
            }
            let c = cell_of(&x);
            let mut clash = false;
            'search: for oz in -1i64..=1 {
                for oy in -1i64..=1 {
                    for ox in -1i64..=1 {
                        let o = [ox, oy, oz];
                        let mut m = [0usize; 3];
                        let mut shift = [0.0; 3];
                        let mut skip = false;
                        for k in 0..3 {
                            let v = c[k] as i64 + o[k];
                            if v < 0 || v >= n[k] as i64 {
                                if !periodic[k] {
                                    skip = true;
                                    break;
                                }
                                shift[k] = if v < 0 { -len[k] } else { len[k] };
                            }
                            m[k] = v.rem_euclid(n[k] as i64) as usize;
                        }
                        if skip {
                            continue;
                        }
                        for &j in &cells[m[0] + n[0] * (m[1] + n[1] * m[2])] {
                            let q = &placed[j as usize];
                            let y = [
                                q.position[0] + shift[0],
                                q.position[1] + shift[1],
                                q.position[2] + shift[2],
                            ];
                            let dmin = r + q.radius + gap;
                            if norm2(sub(y, x)) < dmin * dmin {
                                clash = true;
                                break 'search;
                            }
                        }
                    }
                }
            }
            if !clash {
                cells[c[0] + n[0] * (c[1] + n[1] * c[2])].push(placed.len() as u32);
                placed.push(Placed { position: x, radius: r });
                ok = true;
                break;
            }
        }
        if !ok {
            return Err(DemError::InsertionFailed {
                placed: placed.len(),
                requested,
                attempts: max_attempts,
            });
        }
    }
    Ok(placed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn packing_has_no_overlaps_and_is_reproducible() {
        let d = Domain { lo: [0.0; 3], hi: [1.0, 1.0, 1.0], periodic: [true, true, false] };
        let classes = [SizeClass { diameter: 0.06, count: 300 }, SizeClass { diameter: 0.18, count: 20 }];
        let a = random_packing(&d, d.lo, d.hi, &classes, 0.0, 3, 100_000).unwrap();
        let b = random_packing(&d, d.lo, d.hi, &classes, 0.0, 3, 100_000).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.len(), 320);
        for i in 0..a.len() {
            for j in i + 1..a.len() {
                let dd = d.minimum_image(sub(a[j].position, a[i].position));
                assert!(norm2(dd).sqrt() >= a[i].radius + a[j].radius - 1e-12);
            }
            assert!(a[i].position[2] >= a[i].radius && a[i].position[2] <= 1.0 - a[i].radius);
        }
    }
}
