//! Read-only views of the state: contacts, wall contacts, thermodynamic summary, momentum.

use serde::{Deserialize, Serialize};

use crate::contact::{ContactKernel, LawTable};
use crate::neighbor;
use crate::vec3::{Vec3, add, axpy, cross, norm2, scale, sub};

use super::*;

/// One contact between two spheres, as seen from sphere `a`. For stress tensors
/// (Σ f ⊗ l / V), coordination numbers and sliding fractions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactView {
    /// Index of `a` in the particle columns at the last force pass (the current index until the
    /// next step re-sorts).
    pub index_a: usize,
    /// Current index of `b`.
    pub index_b: usize,
    /// Stable id of `a`.
    pub id_a: u32,
    /// Stable id of `b`.
    pub id_b: u32,
    /// Branch vector from the centre of `a` to the (periodic image of the) centre of `b`, m.
    pub branch: Vec3,
    /// Overlap δ, m.
    pub overlap: f64,
    /// Force on `a` exerted by `b`, N (the force on `b` is its negative).
    pub force: Vec3,
    /// Total normal force magnitude, N.
    pub normal_force: f64,
    /// Normal contact stiffness at the current overlap, N/m: dFn/dδ = 2E*√(R*δ) for
    /// Hertz-Mindlin, kn for Hooke (e.g. the K_sum of the servo law, thesis Eq. 3.4).
    pub normal_stiffness: f64,
    /// The contact reached the Coulomb limit this step.
    pub sliding: bool,
}

/// One sphere–wall contact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallContactView {
    /// Current index of the sphere.
    pub index: usize,
    /// Stable id of the sphere.
    pub id: u32,
    /// Wall index.
    pub wall: usize,
    /// From the sphere centre to the contact point on the plane, m.
    pub branch: Vec3,
    /// Overlap δ = R − distance, m.
    pub overlap: f64,
    /// Force on the sphere, N.
    pub force: Vec3,
    /// Normal force magnitude, N.
    pub normal_force: f64,
    /// Normal contact stiffness at the current overlap, N/m (as in [`ContactView`]).
    pub normal_stiffness: f64,
    /// Sliding this step.
    pub sliding: bool,
}

/// Kinetic and contact summary of the current state.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Thermo {
    /// Step counter.
    pub step: u64,
    /// Simulated time, s.
    pub time: f64,
    /// Translational kinetic energy of free spheres, J.
    pub kinetic_energy: f64,
    /// Rotational kinetic energy of free spheres, J.
    pub rotational_energy: f64,
    /// Sphere–sphere contacts.
    pub contacts: usize,
    /// Sliding sphere–sphere contacts.
    pub sliding_contacts: usize,
    /// Sphere–wall contacts.
    pub wall_contacts: usize,
    /// Largest overlap / (2 R̄) of any contact (a resolution check; well below 0.01 is typical).
    pub max_relative_overlap: f64,
}

impl Simulation {
    /// Iterates over the sphere–sphere contacts of the last force pass.
    pub fn contacts(&self) -> impl Iterator<Item = ContactView> + '_ {
        let shifts = neighbor::shift_table(&self.cfg.domain);
        let p = &self.particles;
        let pl = &self.pairs;
        (0..pl.len()).filter(move |&k| pl.state[k] & IN_CONTACT != 0).map(move |k| {
            let a = pl.a[k] as usize;
            let b = pl.b[k] as usize;
            let branch = add(sub(p.position[b], p.position[a]), shifts[pl.shift[k] as usize]);
            let s = pl.slot(k);
            let (ra, rb) = (p.radius[a], p.radius[b]);
            let overlap = ra + rb - norm2(branch).sqrt();
            let ns = self.cfg.species.len();
            let pair = p.species[a] as usize * ns + p.species[b] as usize;
            ContactView {
                index_a: a,
                index_b: b,
                id_a: p.id[a],
                id_b: p.id[b],
                branch,
                overlap,
                force: s.force,
                normal_force: s.normal_force,
                normal_stiffness: self.pair_stiffness(pair, ra * rb / (ra + rb), overlap, false),
                sliding: s.state & SLIDING != 0,
            }
        })
    }

    /// Iterates over the sphere–wall contacts of the last force pass.
    pub fn wall_contacts(&self) -> impl Iterator<Item = WallContactView> + '_ {
        let p = &self.particles;
        let wl = &self.wall_pairs;
        (0..wl.slots.len()).filter(move |&k| wl.slots[k].state & IN_CONTACT != 0).map(move |k| {
            let i = wl.p[k] as usize;
            let w = &self.walls[wl.w[k] as usize];
            let gap = w.gap(p.position[i]);
            let dist = gap.distance;
            let s = &wl.slots[k];
            let overlap = p.radius[i] - dist;
            let entry = p.species[i] as usize * self.walls.len() + wl.w[k] as usize;
            WallContactView {
                index: i,
                id: p.id[i],
                wall: wl.w[k] as usize,
                branch: scale(gap.normal, -dist),
                overlap,
                force: s.force,
                normal_force: s.normal_force,
                normal_stiffness: self.pair_stiffness(entry, p.radius[i], overlap, true),
                sliding: s.state & SLIDING != 0,
            }
        })
    }

    pub(crate) fn pair_stiffness(
        &self,
        entry: usize,
        effective_radius: f64,
        overlap: f64,
        wall: bool,
    ) -> f64 {
        match &self.law {
            LawTable::Hertz { pairs, walls } => {
                let t = if wall { walls } else { pairs };
                t[entry].normal_stiffness(effective_radius, overlap.max(0.0))
            }
            LawTable::Hooke { pairs, walls } => {
                let t = if wall { walls } else { pairs };
                t[entry].normal_stiffness(effective_radius, overlap)
            }
        }
    }

    /// Number of pairs in the Verlet list (contacts and near misses).
    pub fn neighbor_pairs(&self) -> usize {
        self.pairs.a.len()
    }

    /// Energies and contact counts of the current state.
    pub fn thermo(&self) -> Thermo {
        let p = &self.particles;
        let mut ke = 0.0;
        let mut kr = 0.0;
        for k in 0..p.len() {
            if self.single[k] {
                ke += 0.5 * p.mass[k] * norm2(p.velocity[k]);
                kr += 0.5 * norm2(p.spin[k]) / p.inv_inertia[k];
            }
        }
        for b in 0..self.bodies.len() {
            let (t, r) = self.bodies.kinetic_energy(b);
            ke += t;
            kr += r;
        }
        let mut contacts = 0;
        let mut sliding = 0;
        let mut maxov = 0.0f64;
        for c in self.contacts() {
            contacts += 1;
            if c.sliding {
                sliding += 1;
            }
            maxov = maxov.max(c.overlap / (p.radius[c.index_a] + p.radius[c.index_b]));
        }
        let mut wc = 0;
        for c in self.wall_contacts() {
            wc += 1;
            maxov = maxov.max(c.overlap / (2.0 * p.radius[c.index]));
        }
        Thermo {
            step: self.step,
            time: self.time,
            kinetic_energy: ke,
            rotational_energy: kr,
            contacts,
            sliding_contacts: sliding,
            wall_contacts: wc,
            max_relative_overlap: maxov,
        }
    }

    /// Total linear momentum of the free spheres and the clumps, kg m/s.
    pub fn momentum(&self) -> Vec3 {
        let p = &self.particles;
        let mut m = [0.0; 3];
        for k in 0..p.len() {
            if self.single[k] {
                m = axpy(m, p.mass[k], p.velocity[k]);
            }
        }
        let bd = &self.bodies;
        for b in 0..bd.len() {
            m = axpy(m, bd.mass[b], bd.velocity[b]);
        }
        m
    }

    /// Total angular momentum about the origin of the free spheres and the clumps (spin and
    /// orbital parts; positions as stored, so only meaningful without periodic wrapping),
    /// kg m²/s.
    pub fn angular_momentum(&self) -> Vec3 {
        let p = &self.particles;
        let mut l = [0.0; 3];
        for k in 0..p.len() {
            if self.single[k] {
                l = add(l, scale(cross(p.position[k], p.velocity[k]), p.mass[k]));
                l = axpy(l, 1.0 / p.inv_inertia[k], p.spin[k]);
            }
        }
        let bd = &self.bodies;
        for b in 0..bd.len() {
            l = add(l, scale(cross(bd.position[b], bd.velocity[b]), bd.mass[b]));
            l = add(l, bd.angular_momentum[b]);
        }
        l
    }

    /// True when sphere `index` moves under forces (its group is free; a clump member moves
    /// with its clump).
    pub fn is_free(&self, index: usize) -> bool {
        self.free[index]
    }
}
