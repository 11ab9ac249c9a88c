//! Particle storage: structure of arrays, one column per quantity.
//!
//! Layout: every column has one entry per sphere, in the same (spatially sorted) order. The
//! order changes when the engine re-sorts particles for memory locality, so code outside the
//! engine identifies a sphere by its stable `id` (which also keys the contact history), never by
//! its index across steps. `body` names the rigid body a sphere belongs to (each sphere is its
//! own body until clumps arrive); `group` names its motion group (see [`crate::group`]).

use serde::{Deserialize, Serialize};

use crate::group::GroupId;
use crate::vec3::Vec3;

/// Columns of all spheres (SI units).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Particles {
    /// Stable identifier (unique).
    pub id: Vec<u32>,
    /// Rigid body the sphere belongs to (its own id for a single sphere).
    pub body: Vec<u32>,
    /// Motion group index.
    pub group: Vec<GroupId>,
    /// Species (material) index.
    pub species: Vec<u16>,
    /// Radius R, m.
    pub radius: Vec<f64>,
    /// Mass m, kg.
    pub mass: Vec<f64>,
    /// 1/m, 1/kg.
    pub inv_mass: Vec<f64>,
    /// 1/I for the solid sphere I = (2/5) m R², 1/(kg m²).
    pub inv_inertia: Vec<f64>,
    /// Centre position, m.
    pub position: Vec<Vec3>,
    /// Centre velocity, m/s.
    pub velocity: Vec<Vec3>,
    /// Angular velocity ω, rad/s.
    pub spin: Vec<Vec3>,
    /// Contact force of the last force pass, N (gravity excluded).
    pub force: Vec<Vec3>,
    /// Contact torque of the last force pass, N m.
    pub torque: Vec<Vec3>,
}

impl Particles {
    /// The bits of every sphere's position, velocity, spin, force and torque, in id order: two
    /// states with equal `state_bits` are the same bit for bit (how restarts, thread counts and
    /// engine changes meant to keep the numbers are checked).
    pub fn state_bits(&self) -> Vec<u64> {
        let mut order: Vec<usize> = (0..self.len()).collect();
        order.sort_by_key(|&k| self.id[k]);
        let mut v = Vec::with_capacity(15 * self.len());
        for k in order {
            for c in [self.position[k], self.velocity[k], self.spin[k], self.force[k], self.torque[k]] {
                v.extend(c.iter().map(|x| x.to_bits()));
            }
        }
        v
    }

    /// Number of spheres.
    pub fn len(&self) -> usize {
        self.id.len()
    }

    /// True when there are no spheres.
    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    /// Reorders every column: new index k holds old index `perm[k]`.
    pub(crate) fn permute(&mut self, perm: &[u32]) {
        fn p<T: Copy>(v: &mut Vec<T>, perm: &[u32]) {
            let old = std::mem::take(v);
            *v = perm.iter().map(|&k| old[k as usize]).collect();
        }
        p(&mut self.id, perm);
        p(&mut self.body, perm);
        p(&mut self.group, perm);
        p(&mut self.species, perm);
        p(&mut self.radius, perm);
        p(&mut self.mass, perm);
        p(&mut self.inv_mass, perm);
        p(&mut self.inv_inertia, perm);
        p(&mut self.position, perm);
        p(&mut self.velocity, perm);
        p(&mut self.spin, perm);
        p(&mut self.force, perm);
        p(&mut self.torque, perm);
    }
}

/// A sphere to add to a simulation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParticleSpec {
    /// Stable id; `None` takes the next free id.
    pub id: Option<u32>,
    /// Centre position, m.
    pub position: Vec3,
    /// Radius, m, > 0.
    pub radius: f64,
    /// Species index into the material table.
    pub species: u16,
    /// Motion group (0 = the default free group).
    pub group: GroupId,
    /// Initial velocity, m/s.
    pub velocity: Vec3,
    /// Initial angular velocity, rad/s.
    pub spin: Vec3,
    /// Density override, kg/m³ (`None` = the species density).
    pub density: Option<f64>,
}

impl ParticleSpec {
    /// A resting sphere of species 0 in group 0.
    pub fn new(position: Vec3, radius: f64) -> Self {
        Self {
            id: None,
            position,
            radius,
            species: 0,
            group: 0,
            velocity: [0.0; 3],
            spin: [0.0; 3],
            density: None,
        }
    }
}
