//! The hot-loop layout: the packed copies of each sphere that the force pass reads
//! (geometry in one half line, kinematics in one line) and the per-sphere force sums.

use super::*;

/// Column of the radius R in [`PackedGeometry`] (columns 0–2 hold x, y, z).
pub(crate) const GEO_RADIUS: usize = 3;
/// First column of the spin ω in [`PackedKinematics`] (columns 0–2 hold the velocity v).
pub(crate) const KIN_SPIN: usize = 3;
/// Column of the effective inverse mass (1/m for free spheres, 0 for prescribed ones).
pub(crate) const KIN_INV_MASS: usize = 6;
/// Column of the species index (stored as f64 so that the line is one array of lanes).
pub(crate) const KIN_SPECIES: usize = 7;

/// (x, y, z, R) of one sphere, aligned so that it never straddles two cache lines. Kept as an
/// array (not named fields) because the lane gathers read it column by column
/// (`x.map(|x| x[c])`); the columns are named by [`GEO_RADIUS`].
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(32))]
pub(crate) struct PackedGeometry(pub(crate) [f64; 4]);

/// (vx, vy, vz, ωx, ωy, ωz, 1/m_eff, species) of one sphere, in exactly one 64-byte cache
/// line; an array for the same reason as [`PackedGeometry`], its columns named by
/// [`KIN_SPIN`], [`KIN_INV_MASS`] and [`KIN_SPECIES`].
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(64))]
pub(crate) struct PackedKinematics(pub(crate) [f64; 8]);

/// First column of Σ n × Ft in [`ForceSums`] and in a pair's contribution (columns 0–2 hold the
/// force).
pub(crate) const SUM_CROSS: usize = 3;

/// A sphere's sums in the force pass: force (3) and Σ n × Ft (3). Six numbers, not padded to
/// a cache line: the sums are a pass over memory of their own (zeroed, filled, read), and
/// 48 bytes instead of 64 a sphere is a quarter less of it.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct ForceSums(pub(crate) [f64; 6]);
impl Simulation {
    /// Refreshes the hot copies of every sphere (in place: no allocation).
    pub(crate) fn pack_all(&mut self) {
        let p = &self.particles;
        let n = p.len();
        self.geo.resize(n, PackedGeometry::default());
        self.kin.resize(n, PackedKinematics::default());
        for (k, (g, l)) in self.geo.iter_mut().zip(self.kin.iter_mut()).enumerate() {
            let (x, v, w) = (p.position[k], p.velocity[k], p.spin[k]);
            *g = PackedGeometry([x[0], x[1], x[2], p.radius[k]]);
            *l = PackedKinematics([
                v[0],
                v[1],
                v[2],
                w[0],
                w[1],
                w[2],
                self.eff_inv_mass[k],
                p.species[k] as f64,
            ]);
        }
    }
}
