//! Rigid clumps in the engine: their state, their addition, and their integration.
//!
//! A clump is a rigid body of member spheres ([`crate::clump`]). Its members are ordinary
//! spheres of the particle columns for the contact search and the force pass (so every
//! contact law, wall and measurement sees them), with `body` set to the clump's id (the id of
//! its first member); pairs of members of one clump are dropped from the pair list. The clump
//! itself is integrated, not its members:
//!
//! - Translation: velocity Verlet of the centre of mass, as for spheres:
//!   V += ½Δt (F/M + g), X += Δt V, with F = Σ member forces.
//! - Rotation: the angular momentum L (space frame) takes half kicks L += ½Δt T, with the torque
//!   about the centre of mass T = Σ (r_i × F_i + T_i) (r_i the member's arm); between the kicks
//!   the free rotation over Δt is the symplectic splitting of Dullweber, Leimkuhler &
//!   McLachlan (1997, J. Chem. Phys. 107, 5840) in the quaternion form of Miller et al. (2002,
//!   J. Chem. Phys. 116, 8649, "NO_SQUISH"), as LAMMPS's rigid-body integrators use it: the
//!   kinetic energy Σ L_k²/(2 I_k) is split into its three principal terms, each flowed exactly
//!   (about body axis k by the angle θ = L_k Δt′/I_k: q ← q ⊗ (cos θ/2, sin θ/2 e_k), while the
//!   body-frame L turns by −θ about e_k, keeping the space-frame L fixed), in the symmetric
//!   order 3(½Δt) 2(½Δt) 1(Δt) 2(½Δt) 3(½Δt). Chosen because it is symplectic and
//!   time-reversible (energy errors stay bounded, second order in Δt), conserves the angular
//!   momentum of a free body exactly (up to rounding), carries the gyroscopic term ω × (I ω) of
//!   Euler's equations without an implicit solve, and keeps |q| = 1 by construction (q is still
//!   renormalised each step against rounding).
//! - Members follow rigidly: x_i = X + R(q) b_i (+ the periodic image fixed at the last list
//!   build), v_i = V + ω × r_i, ω_i = ω.
//!
//! The sums over members run in a fixed order, so results do not depend on the thread count.

use serde::{Deserialize, Serialize};

use crate::clump::ClumpShape;
use crate::error::check_range;
use crate::quat::{self, Quat};
use crate::vec3::{Vec3, add, axpy, cross, dot, scale, sub};

use super::*;

/// No clump (the entry of a single sphere in the per-sphere clump table).
pub(crate) const NO_BODY: u32 = u32::MAX;

/// Columns of the rigid clumps (SI units); clump `b`'s members are `member_ids[member_start[b]
/// .. member_start[b + 1]]`.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Bodies {
    /// Clump id (= the id of its first member sphere; the `body` of its members).
    pub id: Vec<u32>,
    /// Mass M, kg.
    pub mass: Vec<f64>,
    /// Volume of the union of the members, m³.
    pub volume: Vec<f64>,
    /// Principal moments of inertia (ascending), kg m².
    pub inertia: Vec<Vec3>,
    /// Centre of mass X, m.
    pub position: Vec<Vec3>,
    /// Centre-of-mass velocity V, m/s.
    pub velocity: Vec<Vec3>,
    /// Orientation: the unit quaternion from the principal (body) frame to the space frame.
    pub orientation: Vec<Quat>,
    /// Angular momentum L about the centre of mass, space frame, kg m²/s.
    pub angular_momentum: Vec<Vec3>,
    /// Angular velocity ω, space frame, rad/s (derived from L and q).
    pub angular_velocity: Vec<Vec3>,
    /// Contact force of the last force pass, N (gravity excluded).
    pub force: Vec<Vec3>,
    /// Contact torque about the centre of mass of the last force pass, N m.
    pub torque: Vec<Vec3>,
    /// First member of each clump (clumps + 1 entries once a clump exists).
    pub member_start: Vec<u32>,
    /// Stable ids of the members.
    pub member_ids: Vec<u32>,
    /// Member centres relative to the centre of mass in the body frame, m.
    pub member_offsets: Vec<Vec3>,
    /// Periodic image of each member at the last list build (what was added when its
    /// position was wrapped), m.
    pub member_images: Vec<Vec3>,
}

impl Bodies {
    /// Number of clumps.
    pub fn len(&self) -> usize {
        self.id.len()
    }

    /// True when there are no clumps.
    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }

    /// The members (indices into `member_ids`) of clump `b`.
    pub fn members(&self, b: usize) -> std::ops::Range<usize> {
        self.member_start[b] as usize..self.member_start[b + 1] as usize
    }

    /// ω = R (I⁻¹ (Rᵀ L)) of clump `b` at orientation `q`.
    pub(crate) fn omega_of(inertia: Vec3, q: Quat, l: Vec3) -> Vec3 {
        let r = quat::to_matrix(q);
        let lb = quat::mat_t_vec(&r, l);
        quat::mat_vec(&r, [lb[0] / inertia[0], lb[1] / inertia[1], lb[2] / inertia[2]])
    }

    /// Kinetic energy of clump `b`: translational ½ M V², rotational ½ ω · L.
    pub fn kinetic_energy(&self, b: usize) -> (f64, f64) {
        let v = self.velocity[b];
        (0.5 * self.mass[b] * dot(v, v), 0.5 * dot(self.angular_velocity[b], self.angular_momentum[b]))
    }
}

/// The free rotation of one body over `dt` (the splitting of the module documentation):
/// returns the new orientation; the space-frame angular momentum `l` is unchanged.
pub(crate) fn rotate_free(q: Quat, l: Vec3, inertia: Vec3, dt: f64) -> Quat {
    let mut q = q;
    let mut lb = quat::mat_t_vec(&quat::to_matrix(q), l);
    let h = 0.5 * dt;
    for (k, tau) in [(2usize, h), (1, h), (0, dt), (1, h), (2, h)] {
        let theta = lb[k] / inertia[k] * tau;
        let (s, c) = (0.5 * theta).sin_cos();
        let mut e = [c, 0.0, 0.0, 0.0];
        e[1 + k] = s;
        q = quat::mul(q, e);
        // The body-frame L turns by −θ about axis k (sin θ, cos θ by the double-angle
        // identities: one sin_cos per sub-step).
        let (st, ct) = (2.0 * s * c, c * c - s * s);
        let (i, j) = ((k + 1) % 3, (k + 2) % 3);
        let (li, lj) = (lb[i], lb[j]);
        lb[i] = ct * li + st * lj;
        lb[j] = -st * li + ct * lj;
    }
    quat::normalize(q)
}

/// A clump to add to a simulation.
#[derive(Clone, Copy, Debug)]
pub struct ClumpSpec<'a> {
    /// Its shape.
    pub shape: &'a ClumpShape,
    /// Length factor applied to the template (> 0); see [`ClumpShape::scale_for_volume`].
    pub scale: f64,
    /// Centre of mass, m.
    pub position: Vec3,
    /// Orientation of the template frame in space (unit quaternion; normalised here).
    pub orientation: Quat,
    /// Species of the members.
    pub species: u16,
    /// Density override, kg/m³ (`None` = the species density).
    pub density: Option<f64>,
    /// Centre-of-mass velocity, m/s.
    pub velocity: Vec3,
    /// Angular velocity (space frame), rad/s.
    pub angular_velocity: Vec3,
}

impl<'a> ClumpSpec<'a> {
    /// A resting clump of species 0 at `position` with orientation `orientation`.
    pub fn new(shape: &'a ClumpShape, scale: f64, position: Vec3, orientation: Quat) -> Self {
        Self {
            shape,
            scale,
            position,
            orientation,
            species: 0,
            density: None,
            velocity: [0.0; 3],
            angular_velocity: [0.0; 3],
        }
    }
}

impl Simulation {
    /// The rigid clumps.
    pub fn bodies(&self) -> &Bodies {
        &self.bodies
    }

    /// Index of the clump sphere `index` belongs to (`None` for a single sphere).
    ///
    /// Clump indices, like sphere indices, change when the spheres are re-sorted (every
    /// [`SimConfig::sort_interval`](crate::SimConfig::sort_interval) list builds; the clumps
    /// follow their members' order); a clump's id
    /// (`bodies().id`, its first member's id) does not: [`Simulation::clump_index`] finds it.
    pub fn clump_of(&self, index: usize) -> Option<usize> {
        let b = self.clump_of[index];
        (b != NO_BODY).then_some(b as usize)
    }

    /// Current index of the clump with id `clump_id` (`None` if there is none).
    pub fn clump_index(&self, clump_id: u32) -> Option<usize> {
        let k = self.index_of(clump_id)?;
        self.clump_of(k).filter(|&b| self.bodies.id[b] == clump_id)
    }

    /// Puts the clumps in the order of their first members' sphere indices (after a re-sort
    /// of the spheres), so that the per-clump passes (member placement, force and torque sums,
    /// rotation) walk the clump and sphere columns in step instead of jumping through them. Each
    /// clump keeps its members in their order, so every per-clump sum is formed as before; only
    /// sums over all clumps (kinetic energy) change order.
    pub(crate) fn sort_bodies_by_members(&mut self) {
        let bd = &self.bodies;
        let nb = bd.len();
        if nb == 0 {
            return;
        }
        let first: Vec<u32> =
            (0..nb).map(|b| self.id_index[bd.member_ids[bd.member_start[b] as usize] as usize]).collect();
        let mut order: Vec<u32> = (0..nb as u32).collect();
        order.sort_by_key(|&b| first[b as usize]);
        if order.iter().enumerate().all(|(k, &b)| k as u32 == b) {
            return;
        }
        let old = std::mem::take(&mut self.bodies);
        let pick = |v: &[Vec3]| -> Vec<Vec3> { order.iter().map(|&b| v[b as usize]).collect() };
        let mut new = Bodies {
            id: order.iter().map(|&b| old.id[b as usize]).collect(),
            mass: order.iter().map(|&b| old.mass[b as usize]).collect(),
            volume: order.iter().map(|&b| old.volume[b as usize]).collect(),
            inertia: pick(&old.inertia),
            position: pick(&old.position),
            velocity: pick(&old.velocity),
            orientation: order.iter().map(|&b| old.orientation[b as usize]).collect(),
            angular_momentum: pick(&old.angular_momentum),
            angular_velocity: pick(&old.angular_velocity),
            force: pick(&old.force),
            torque: pick(&old.torque),
            member_start: Vec::with_capacity(nb + 1),
            member_ids: Vec::with_capacity(old.member_ids.len()),
            member_offsets: Vec::with_capacity(old.member_ids.len()),
            member_images: Vec::with_capacity(old.member_ids.len()),
        };
        new.member_start.push(0);
        for &b in &order {
            for j in old.members(b as usize) {
                new.member_ids.push(old.member_ids[j]);
                new.member_offsets.push(old.member_offsets[j]);
                new.member_images.push(old.member_images[j]);
            }
            new.member_start.push(new.member_ids.len() as u32);
        }
        self.bodies = new;
        self.refresh_clump_tables();
    }

    /// Adds a rigid clump (its members join group 0, the free group); returns its index.
    /// Errors name the bad field.
    pub fn add_clump(&mut self, c: &ClumpSpec<'_>) -> Result<usize, DemError> {
        check_range("clump.scale", c.scale, 0.0, 1e12, true, false)?;
        for k in 0..3 {
            check_range("clump.position", c.position[k], f64::NEG_INFINITY, f64::INFINITY, true, true)?;
            check_range("clump.velocity", c.velocity[k], f64::NEG_INFINITY, f64::INFINITY, true, true)?;
            check_range(
                "clump.angular_velocity",
                c.angular_velocity[k],
                f64::NEG_INFINITY,
                f64::INFINITY,
                true,
                true,
            )?;
        }
        let qn: f64 = c.orientation.iter().map(|x| x * x).sum();
        if !(qn.is_finite() && qn > 0.0) {
            return Err(DemError::InvalidSetup(format!(
                "clump.orientation = {:?} is not a rotation (a non-zero finite quaternion)",
                c.orientation
            )));
        }
        let sp =
            self.cfg.species.get(c.species as usize).ok_or_else(|| {
                DemError::InvalidSetup(format!("clump.species = {} does not exist", c.species))
            })?;
        let rho = c.density.unwrap_or(sp.density);
        check_range("clump.density", rho, 0.0, f64::INFINITY, true, true)?;
        let shape = c.shape;
        let s = c.scale;
        let volume = shape.properties.volume * s.powi(3);
        let mass = rho * volume;
        let inertia = scale(shape.principal_inertia, rho * s.powi(5));
        let q = quat::normalize(quat::mul(quat::normalize(c.orientation), shape.principal_to_template));
        let r = quat::to_matrix(q);
        let omega = c.angular_velocity;
        let lb = quat::mat_t_vec(&r, omega);
        let l = quat::mat_vec(&r, [inertia[0] * lb[0], inertia[1] * lb[1], inertia[2] * lb[2]]);
        // Members: each carries a share of the mass proportional to its own sphere's volume
        // (so that sums over spheres give the clump's mass); contacts use the clump's mass.
        let r3: f64 = shape.template.spheres.iter().map(|m| m.radius.powi(3)).sum();
        let first_member = self.bodies.member_ids.len();
        let mut ids = Vec::with_capacity(shape.member_offsets.len());
        for (k, m) in shape.template.spheres.iter().enumerate() {
            let b = scale(shape.member_offsets[k], s);
            let arm = quat::mat_vec(&r, b);
            let mut spec = ParticleSpec::new(add(c.position, arm), m.radius * s);
            spec.species = c.species;
            spec.velocity = add(c.velocity, cross(omega, arm));
            spec.spin = omega;
            spec.density = Some(rho);
            let idx = match self.add_particle(spec) {
                Ok(i) => i,
                Err(e) => {
                    self.remove_last_particles(ids.len());
                    return Err(e);
                }
            };
            let share = mass * m.radius.powi(3) / r3;
            let p = &mut self.particles;
            p.mass[idx] = share;
            p.inv_mass[idx] = 1.0 / share;
            p.inv_inertia[idx] = 0.0;
            ids.push((p.id[idx], b));
        }
        let body_id = ids[0].0;
        let bd = &mut self.bodies;
        if bd.member_start.is_empty() {
            bd.member_start.push(0);
        }
        for &(id, b) in &ids {
            let k = self.id_index[id as usize] as usize;
            self.particles.body[k] = body_id;
            bd.member_ids.push(id);
            bd.member_offsets.push(b);
            bd.member_images.push([0.0; 3]);
        }
        bd.id.push(body_id);
        bd.mass.push(mass);
        bd.volume.push(volume);
        bd.inertia.push(inertia);
        bd.position.push(c.position);
        bd.velocity.push(c.velocity);
        bd.orientation.push(q);
        bd.angular_momentum.push(l);
        bd.angular_velocity.push(Bodies::omega_of(inertia, q, l));
        bd.force.push([0.0; 3]);
        bd.torque.push([0.0; 3]);
        bd.member_start.push(bd.member_ids.len() as u32);
        let b = bd.len() - 1;
        // The per-sphere tables, for this clump's members only (a full refresh per clump
        // would make adding n clumps O(n²)).
        for j in first_member..bd.member_ids.len() {
            let k = self.id_index[bd.member_ids[j] as usize];
            self.clump_of[k as usize] = b as u32;
            self.member_slot[k as usize] = j as u32;
            self.single[k as usize] = false;
            self.eff_inv_mass[k as usize] = 1.0 / mass;
            self.member_index.push(k);
            self.member_body.push(b as u32);
            self.member_arms.push(quat::mat_vec(&r, bd.member_offsets[j]));
        }
        self.list_valid = false;
        self.forces_valid = false;
        Ok(self.bodies.len() - 1)
    }

    /// Adds the sphere `s`, or, with `clump = Some((shape, orientation))`, a clump of `shape`
    /// with the sphere's volume in its place (centroid at its centre, template orientation
    /// `orientation`, the sphere's species, density and velocity; its spin as the clump's
    /// angular velocity), as a `[clumps]` replacement does. Returns the sphere's index or the
    /// clump's first member's.
    pub fn add_sphere_or_clump(
        &mut self,
        s: ParticleSpec,
        clump: Option<(&ClumpShape, Quat)>,
    ) -> Result<usize, DemError> {
        let Some((shape, q)) = clump else {
            return self.add_particle(s);
        };
        if s.group != 0 || s.id.is_some() {
            return Err(DemError::InvalidSetup(
                "a sphere replaced by a clump must be in group 0 and take the next free id".into(),
            ));
        }
        check_range("particle.radius", s.radius, 0.0, f64::INFINITY, true, true)?;
        let mut c = ClumpSpec::new(shape, shape.scale_for_volume(2.0 * s.radius), s.position, q);
        c.species = s.species;
        c.density = s.density;
        c.velocity = s.velocity;
        c.angular_velocity = s.spin;
        let b = self.add_clump(&c)?;
        let first = self.bodies.member_start[b] as usize;
        Ok(self.member_index[first] as usize)
    }

    /// Scales clump `b` by `factor` about its centre of mass (member radii and offsets ×f,
    /// mass and volume ×f³, inertia ×f⁵; the angular velocity is kept), e.g. to grow a loose
    /// packing as [`Simulation::set_radius`] does for spheres.
    pub fn scale_clump(&mut self, b: usize, factor: f64) -> Result<(), DemError> {
        check_range("clump scale factor", factor, 0.0, 1e6, true, false)?;
        if b >= self.bodies.len() {
            return Err(DemError::InvalidSetup(format!("no clump {b}")));
        }
        let (f3, f5) = (factor.powi(3), factor.powi(5));
        let bd = &mut self.bodies;
        bd.mass[b] *= f3;
        bd.volume[b] *= f3;
        bd.inertia[b] = scale(bd.inertia[b], f5);
        bd.angular_momentum[b] = scale(bd.angular_momentum[b], f5);
        let r = quat::to_matrix(bd.orientation[b]);
        for j in bd.members(b) {
            bd.member_offsets[j] = scale(bd.member_offsets[j], factor);
            let arm = quat::mat_vec(&r, bd.member_offsets[j]);
            self.member_arms[j] = arm;
            let k = self.member_index[j] as usize;
            let p = &mut self.particles;
            p.radius[k] *= factor;
            p.mass[k] *= f3;
            p.inv_mass[k] = 1.0 / p.mass[k];
            p.position[k] = add(add(bd.position[b], arm), bd.member_images[j]);
            p.velocity[k] = add(bd.velocity[b], cross(bd.angular_velocity[b], arm));
            self.eff_inv_mass[k] = 1.0 / bd.mass[b];
        }
        self.list_valid = false;
        self.forces_valid = false;
        Ok(())
    }

    /// Sets the centre-of-mass velocity and the angular velocity (space frame) of clump `b`
    /// between steps (e.g. to remove the velocities after a growth stage; setting its members'
    /// velocity columns does nothing, they follow the clump).
    pub fn set_clump_velocity(
        &mut self,
        b: usize,
        velocity: Vec3,
        angular_velocity: Vec3,
    ) -> Result<(), DemError> {
        if b >= self.bodies.len() {
            return Err(DemError::InvalidSetup(format!("no clump {b}")));
        }
        for k in 0..3 {
            check_range("clump.velocity", velocity[k], f64::NEG_INFINITY, f64::INFINITY, true, true)?;
            check_range(
                "clump.angular_velocity",
                angular_velocity[k],
                f64::NEG_INFINITY,
                f64::INFINITY,
                true,
                true,
            )?;
        }
        let bd = &mut self.bodies;
        let (i, q) = (bd.inertia[b], bd.orientation[b]);
        let r = quat::to_matrix(q);
        let lb = quat::mat_t_vec(&r, angular_velocity);
        bd.velocity[b] = velocity;
        bd.angular_momentum[b] = quat::mat_vec(&r, [i[0] * lb[0], i[1] * lb[1], i[2] * lb[2]]);
        bd.angular_velocity[b] = Bodies::omega_of(i, q, bd.angular_momentum[b]);
        for j in bd.members(b) {
            let k = self.member_index[j] as usize;
            let arm = self.member_arms[j];
            let u = add(velocity, cross(bd.angular_velocity[b], arm));
            // The hot copies follow at the next step's drift.
            self.particles.velocity[k] = u;
            self.particles.spin[k] = bd.angular_velocity[b];
        }
        Ok(())
    }

    /// Drops the last `n` spheres added (undoing a clump whose later member was refused).
    fn remove_last_particles(&mut self, n: usize) {
        for _ in 0..n {
            let p = &mut self.particles;
            let id = p.id.pop().expect("a sphere to remove");
            p.body.pop();
            let g = p.group.pop().expect("its group");
            p.species.pop();
            p.radius.pop();
            p.mass.pop();
            p.inv_mass.pop();
            p.inv_inertia.pop();
            p.position.pop();
            p.velocity.pop();
            p.spin.pop();
            p.force.pop();
            p.torque.pop();
            self.free.pop();
            self.single.pop();
            self.clump_of.pop();
            self.member_slot.pop();
            self.eff_inv_mass.pop();
            self.group_members[g as usize].pop();
            self.id_index[id as usize] = u32::MAX;
        }
    }

    /// The per-sphere clump table (`clump_of`), the single-sphere mask and the members'
    /// current indices; the contact mass of members (1/M_eff = 1/M of their clump).
    pub(crate) fn refresh_clump_tables(&mut self) {
        let n = self.particles.len();
        self.clump_of.clear();
        self.clump_of.resize(n, NO_BODY);
        self.member_slot.clear();
        self.member_slot.resize(n, NO_BODY);
        self.member_index.clear();
        self.member_body.clear();
        let bd = &self.bodies;
        for b in 0..bd.len() {
            for j in bd.members(b) {
                let k = self.id_index[bd.member_ids[j] as usize];
                self.clump_of[k as usize] = b as u32;
                self.member_slot[k as usize] = j as u32;
                self.member_index.push(k);
                self.member_body.push(b as u32);
                self.eff_inv_mass[k as usize] = 1.0 / bd.mass[b];
            }
        }
        self.single.clear();
        self.single.extend(self.free.iter().zip(&self.clump_of).map(|(&f, &b)| f && b == NO_BODY));
        self.member_arms.resize(self.bodies.member_ids.len(), [0.0; 3]);
        self.refresh_member_arms();
    }

    /// r_i = R(q) b_i of every member.
    pub(crate) fn refresh_member_arms(&mut self) {
        use rayon::prelude::*;
        let bd = &self.bodies;
        let body = &self.member_body;
        // Each member on its own: the split changes no bit.
        self.member_arms.par_iter_mut().enumerate().with_min_len(2048).for_each(|(j, arm)| {
            let r = quat::to_matrix(bd.orientation[body[j] as usize]);
            *arm = quat::mat_vec(&r, bd.member_offsets[j]);
        });
    }

    /// The share of its own sphere's volume that sphere `index` adds to the solid volume: 1 for
    /// a single sphere; for a clump member V_clump / Σ V_member spheres (< 1 where members
    /// overlap), the same for every member of a clump, so that member volumes (or slices of
    /// them, as in a layer's solid fraction, thesis Eq. 3.11) sum to the clump's true volume.
    /// The overlap is spread over the members in proportion to their volumes: exact for whole
    /// clumps, an approximation for slices through one.
    pub fn volume_share(&self, index: usize) -> f64 {
        match self.clump_of[index] {
            NO_BODY => 1.0,
            b => {
                let b = b as usize;
                let bd = &self.bodies;
                let spheres: f64 = bd
                    .members(b)
                    .map(|j| {
                        let r = self.particles.radius[self.member_index[j] as usize];
                        4.0 / 3.0 * std::f64::consts::PI * r * r * r
                    })
                    .sum();
                bd.volume[b] / spheres
            }
        }
    }

    /// The contact (effective) mass of sphere `k`: its clump's mass for a member.
    pub(crate) fn contact_mass(&self, k: usize) -> f64 {
        match self.clump_of[k] {
            NO_BODY => self.particles.mass[k],
            b => self.bodies.mass[b as usize],
        }
    }

    /// First half kick and drift of every clump (V, L kicked by ½Δt; X, q advanced by Δt),
    /// then its members placed and their hot copies refreshed.
    pub(crate) fn drift_bodies(&mut self, h: f64, dt: f64, g: Vec3) {
        if self.bodies.is_empty() {
            return;
        }
        use rayon::prelude::*;
        let bd = &mut self.bodies;
        // Each clump on its own (no sums across clumps), so the parallel split changes no bit.
        let state = bd
            .velocity
            .par_iter_mut()
            .zip(bd.angular_momentum.par_iter_mut())
            .zip(bd.position.par_iter_mut())
            .zip(bd.orientation.par_iter_mut())
            .zip(bd.angular_velocity.par_iter_mut());
        let given = bd.force.par_iter().zip(&bd.torque).zip(&bd.mass).zip(&bd.inertia);
        state.zip(given).with_min_len(512).for_each(|(((((v, l), x), q), w), (((f, t), m), i))| {
            let im = 1.0 / m;
            *v =
                [v[0] + h * (f[0] * im + g[0]), v[1] + h * (f[1] * im + g[1]), v[2] + h * (f[2] * im + g[2])];
            *l = axpy(*l, h, *t);
            *x = axpy(*x, dt, *v);
            *q = rotate_free(*q, *l, *i, dt);
            *w = Bodies::omega_of(*i, *q, *l);
        });
        self.refresh_member_arms();
        self.place_members(true);
    }

    /// Member positions (when `positions`), velocities and spins from their clumps, and their
    /// hot copies.
    pub(crate) fn place_members(&mut self, positions: bool) {
        use rayon::prelude::*;
        let bd = &self.bodies;
        let (slot, body, arms) = (&self.member_slot, &self.member_body, &self.member_arms);
        let p = &mut self.particles;
        let radius = &p.radius;
        // In sphere order, each sphere on its own (no scattered writes, and the split changes
        // no bit); single spheres are skipped.
        p.position
            .par_iter_mut()
            .zip(p.velocity.par_iter_mut())
            .zip(p.spin.par_iter_mut())
            .zip(self.geo.par_iter_mut())
            .zip(self.kin.par_iter_mut())
            .enumerate()
            .with_min_len(2048)
            .for_each(|(k, ((((x, v), w), g), ki))| {
                let j = slot[k];
                if j == NO_BODY {
                    return;
                }
                let j = j as usize;
                let b = body[j] as usize;
                let arm = arms[j];
                let om = bd.angular_velocity[b];
                if positions {
                    *x = add(add(bd.position[b], arm), bd.member_images[j]);
                }
                *v = add(bd.velocity[b], cross(om, arm));
                *w = om;
                *g = PackedGeometry([x[0], x[1], x[2], radius[k]]);
                let ki = &mut ki.0;
                ki[..3].copy_from_slice(v);
                ki[KIN_SPIN..KIN_SPIN + 3].copy_from_slice(&om);
            });
    }

    /// Sums the members' forces and torques into their clumps (in member order) and, with
    /// `kick = Some((h, g))`, gives the clumps their second half kick and the members their
    /// new velocities.
    pub(crate) fn finish_bodies(&mut self, kick: Option<(f64, Vec3)>) {
        if self.bodies.is_empty() {
            return;
        }
        use rayon::prelude::*;
        let bd = &mut self.bodies;
        let (p, index, arms) = (&self.particles, &self.member_index, &self.member_arms);
        let starts = &bd.member_start;
        let state = bd
            .force
            .par_iter_mut()
            .zip(bd.torque.par_iter_mut())
            .zip(bd.velocity.par_iter_mut())
            .zip(bd.angular_momentum.par_iter_mut())
            .zip(bd.angular_velocity.par_iter_mut());
        let given = bd.mass.par_iter().zip(&bd.inertia).zip(&bd.orientation);
        // Each clump sums its own members in member order: no sum spans clumps, so the
        // parallel split changes no bit.
        state.zip(given).enumerate().with_min_len(512).for_each(
            |(b, (((((fb, tb), v), l), w), ((m, i), q)))| {
                let mut f = [0.0; 3];
                let mut t = [0.0; 3];
                for j in starts[b] as usize..starts[b + 1] as usize {
                    let k = index[j] as usize;
                    f = add(f, p.force[k]);
                    t = add(t, add(cross(arms[j], p.force[k]), p.torque[k]));
                }
                *fb = f;
                *tb = t;
                if let Some((h, g)) = kick {
                    let im = 1.0 / m;
                    *v = [
                        v[0] + h * (f[0] * im + g[0]),
                        v[1] + h * (f[1] * im + g[1]),
                        v[2] + h * (f[2] * im + g[2]),
                    ];
                    *l = axpy(*l, h, t);
                    *w = Bodies::omega_of(*i, *q, *l);
                }
            },
        );
        if kick.is_some() {
            self.place_members(false);
        }
    }

    /// At a list build, after the spheres were wrapped into the box: wraps each clump's
    /// centre and records each member's image (its wrapped position minus X + r_i).
    pub(crate) fn wrap_bodies(&mut self) {
        let domain = self.cfg.domain;
        let bd = &mut self.bodies;
        for b in 0..bd.len() {
            bd.position[b] = domain.wrap(bd.position[b]);
            for j in bd.member_start[b] as usize..bd.member_start[b + 1] as usize {
                let k = self.member_index[j] as usize;
                bd.member_images[j] =
                    sub(self.particles.position[k], add(bd.position[b], self.member_arms[j]));
            }
        }
    }
}
