//! The simulation: state, time stepping (velocity Verlet), neighbour-list maintenance, the force
//! pass and the records (group and wall loads) that controllers read.
//!
//! # Step
//! 1. Half kick and drift of free spheres: v += ½Δt (F/m + g), ω += ½Δt T/I, x += Δt v.
//!    Prescribed groups move rigidly with their V, Ω; walls translate with their velocity.
//! 2. Rebuild the neighbour list when a pair could have closed the skin since the last build
//!    (sum of the two largest displacements, or the diagonal of their bounding box, > skin; see
//!    `needs_rebuild`); every `sort_interval` rebuilds re-sort the columns by cell.
//! 3. Force pass: fixed chunks of consecutive spheres compute their pairs in parallel into
//!    their own accumulators (no shared writes); contributions to spheres of other chunks go to
//!    the chunk's outbox and are added afterwards in chunk order. Wall contacts follow in fixed
//!    order. The chunks do not depend on the number of threads, so neither do the results.
//!    Within a chunk a branch-free distance sweep (two pairs per iteration, in lanes) lists the
//!    touching pairs, then a contact sweep gathers their inputs and evaluates them four at a
//!    time in lanes (`PackedKernel`, lane by lane the bits of the scalar kernel) and adds
//!    their contributions in pair order. A pair out of contact has state 0 and its record is
//!    not cleared (`PairList::slot`).
//! 4. Record the load on every group and wall.
//! 5. Second half kick of free spheres (fused with the gather of step 3).
//! 6. Every [`HEALTH_CHECK_INTERVAL`] steps, [`Simulation::check_health`]: a non-finite state
//!    or an overlap beyond [`MAX_OVERLAP_FRACTION`] of a radius stops the run with
//!    [`DemError::Unstable`].
//!
//! # Files
//! | file | job |
//! |---|---|
//! | `mod.rs` | [`SimConfig`], [`Simulation`]: building, adding spheres and groups, the step |
//! | `layout.rs` | the packed hot-loop copies of each sphere and the per-sphere force sums |
//! | `pairs.rs` | pair and wall-candidate lists, the rebuild rule, spatial sorting, history transfer |
//! | `force.rs` | the force pass (chunks, lanes, cross-chunk gather) and the group and wall loads |
//! | `integrate.rs` | velocity Verlet: half kicks, drift, prescribed rigid motion, the parallel split |
//! | `walls.rs` | adding walls, their motion and loads |
//! | `views.rs` | contacts, wall contacts, [`Thermo`], momentum |
//! | `saved.rs` | the saved state behind checkpoints and its restoration |
//! | `health.rs` | the periodic check of the engine's own health |

mod bodies;
pub(crate) mod force;
mod health;
mod integrate;
pub(crate) mod layout;
mod pairs;
mod saved;
#[cfg(test)]
mod tests;
mod views;
mod walls;

use bodies::NO_BODY;
pub use bodies::{Bodies, ClumpSpec};
use force::*;
pub use health::{HEALTH_CHECK_INTERVAL, MAX_OVERLAP_FRACTION};
use integrate::*;
use layout::*;
pub(crate) use pairs::pair_key;
use pairs::*;
pub(crate) use saved::SavedState;
pub use views::{ContactView, Thermo, WallContactView};

use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

use crate::contact::{ContactModel, LawTable};
use crate::domain::Domain;
use crate::error::{DemError, check_range};
use crate::group::{Group, GroupId, Load, Motion};
use crate::material::Material;
use crate::particles::{ParticleSpec, Particles};
use crate::passes::{Pass, Stopwatch, timed};
use crate::vec3::Vec3;
use crate::wall::Wall;

/// Spheres per force-pass chunk: the force pass works on fixed chunks of this many consecutive
/// spheres, whatever the number of threads, so the summation order (and every result) does not
/// depend on the thread count (docs/dem.md, "Threads and determinism"). A test of thread
/// independence must span several chunks.
pub const FORCE_CHUNK: usize = 2048;

/// Largest particle id (the engine keeps a table from id to index with one entry per id up to
/// the largest: 2²⁶ ids are 256 MiB of table).
pub const MAX_PARTICLE_ID: u32 = 1 << 26;

/// Largest accepted magnitude of a gravity component, m/s² (SimConfig::gravity).
pub const MAX_GRAVITY: f64 = 1e6;

/// State bit: the pair is in contact.
const IN_CONTACT: u8 = 1;
/// State bit: the contact slid this step.
const SLIDING: u8 = 2;

/// Settings of a simulation that are fixed when it is built.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimConfig {
    /// The box.
    pub domain: Domain,
    /// Material table (species 0, 1, …).
    pub species: Vec<Material>,
    /// Contact law.
    pub contact: ContactModel,
    /// Gravity g, m/s².
    pub gravity: Vec3,
    /// Verlet skin, m (> 0).
    pub skin: f64,
    /// Re-sort the columns by cell every this many neighbour rebuilds (0 = never).
    pub sort_interval: u32,
}

impl SimConfig {
    /// A configuration with one species, no gravity, the default Hertz-Mindlin PFC law and a
    /// skin of 0.1 × `typical_diameter`.
    pub fn new(domain: Domain, material: Material, typical_diameter: f64) -> Self {
        Self {
            domain,
            species: vec![material],
            contact: ContactModel::default(),
            gravity: [0.0; 3],
            skin: 0.1 * typical_diameter,
            sort_interval: 20,
        }
    }
}

/// A DEM simulation of spheres.
#[derive(Clone, Debug)]
pub struct Simulation {
    cfg: SimConfig,
    law: LawTable,
    /// Sphere columns. Read freely; change positions/velocities only between steps (the engine
    /// notices moved particles through the skin check).
    pub particles: Particles,
    walls: Vec<Wall>,
    wall_loads: Vec<Load>,
    groups: Vec<Group>,
    group_members: Vec<Vec<u32>>,
    /// Moves under forces (its group is free): single spheres and clump members.
    free: Vec<bool>,
    /// Integrated as a sphere of its own (free and in no clump).
    single: Vec<bool>,
    /// Per sphere, the index of its clump ([`NO_BODY`] for a single sphere).
    clump_of: Vec<u32>,
    /// The rigid clumps.
    bodies: Bodies,
    /// Current sphere index of each clump member (parallel to `bodies.member_ids`).
    member_index: Vec<u32>,
    /// The clump of each member (parallel to `bodies.member_ids`).
    member_body: Vec<u32>,
    /// Per sphere, its place in `bodies.member_ids` ([`NO_BODY`] for a single sphere).
    member_slot: Vec<u32>,
    /// r_i = R(q) b_i of each clump member (parallel to `bodies.member_ids`).
    member_arms: Vec<Vec3>,
    eff_inv_mass: Vec<f64>,
    dt: f64,
    time: f64,
    step: u64,
    next_id: u32,
    rebuilds: u64,
    rebuilds_since_sort: u32,
    ref_positions: Vec<Vec3>,
    wall_ref_points: Vec<Vec3>,
    pairs: PairList,
    /// The previous pair list (read for the history transfer at a rebuild; its buffers are
    /// reused for the next list).
    spare: PairList,
    wall_pairs: WallCandidates,
    list_valid: bool,
    forces_valid: bool,
    id_index: Vec<u32>,
    /// Hot copies for the force pass, written where the columns change (drift, prescribed
    /// motion, rebuild): (x, y, z, R) and (vx, vy, vz, ωx, ωy, ωz, 1/m_eff, species).
    geo: Vec<PackedGeometry>,
    kin: Vec<PackedKinematics>,
    /// Reused accumulator of the one-thread force scatter (force, n × Ft).
    scratch: Vec<ForceSums>,
    /// Per force-pass chunk, its contributions to spheres of other chunks and its list of
    /// touching pairs (reused buffers).
    outbox: Vec<ChunkBufs>,
    /// Random stream owned by the simulation (for controllers and insertions during a run);
    /// saved in checkpoints.
    pub rng: Xoshiro256PlusPlus,
}

impl Simulation {
    /// Builds an empty simulation. Group 0 (`"free"`, [`Motion::Free`]) exists from the start.
    pub fn new(cfg: SimConfig) -> Result<Self, DemError> {
        cfg.domain.validate()?;
        if cfg.species.is_empty() {
            return Err(DemError::InvalidSetup("at least one material (species) is required".into()));
        }
        for (k, m) in cfg.species.iter().enumerate() {
            m.validate(&format!("species[{k}]"))?;
        }
        check_range("skin", cfg.skin, 0.0, f64::INFINITY, true, true)?;
        for k in 0..3 {
            // 10⁶ m/s² is 10⁵ g: far beyond any granular flow (and beyond LJ-unit set-ups,
            // where g ~ 1); larger finite values can only be typing errors and blow the run up.
            check_range(&format!("gravity[{k}]"), cfg.gravity[k], -MAX_GRAVITY, MAX_GRAVITY, false, false)?;
        }
        let law = LawTable::build(&cfg.contact, &cfg.species, &[])?;
        Ok(Self {
            cfg,
            law,
            particles: Particles::default(),
            walls: Vec::new(),
            wall_loads: Vec::new(),
            groups: vec![Group {
                name: "free".into(),
                motion: Motion::Free,
                velocity: [0.0; 3],
                angular_velocity: [0.0; 3],
                center: [0.0; 3],
                force: [0.0; 3],
                torque: [0.0; 3],
            }],
            group_members: vec![Vec::new()],
            free: Vec::new(),
            single: Vec::new(),
            clump_of: Vec::new(),
            bodies: Bodies::default(),
            member_index: Vec::new(),
            member_body: Vec::new(),
            member_slot: Vec::new(),
            member_arms: Vec::new(),
            eff_inv_mass: Vec::new(),
            dt: 0.0,
            time: 0.0,
            step: 0,
            next_id: 1,
            rebuilds: 0,
            rebuilds_since_sort: 0,
            ref_positions: Vec::new(),
            wall_ref_points: Vec::new(),
            pairs: PairList::default(),
            spare: PairList::default(),
            wall_pairs: WallCandidates::default(),
            list_valid: false,
            forces_valid: false,
            id_index: Vec::new(),
            geo: Vec::new(),
            kin: Vec::new(),
            scratch: Vec::new(),
            outbox: Vec::new(),
            rng: Xoshiro256PlusPlus::seed_from_u64(0),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &SimConfig {
        &self.cfg
    }

    /// Adds a motion group and returns its id. Prescribed groups start at rest with the given centre.
    pub fn add_group(&mut self, name: &str, motion: Motion, center: Vec3) -> GroupId {
        self.groups.push(Group {
            name: name.to_string(),
            motion,
            velocity: [0.0; 3],
            angular_velocity: [0.0; 3],
            center,
            force: [0.0; 3],
            torque: [0.0; 3],
        });
        self.group_members.push(Vec::new());
        (self.groups.len() - 1) as GroupId
    }

    /// The groups (with their last recorded loads).
    pub fn groups(&self) -> &[Group] {
        &self.groups
    }

    /// Sets the rigid velocity of a prescribed group for the coming steps (a controller calls
    /// this before each step). Errors for unknown or free groups.
    pub fn set_group_velocity(
        &mut self,
        group: GroupId,
        velocity: Vec3,
        angular_velocity: Vec3,
    ) -> Result<(), DemError> {
        let g = self
            .groups
            .get_mut(group as usize)
            .ok_or_else(|| DemError::InvalidSetup(format!("no group {group}")))?;
        if g.motion != Motion::Prescribed {
            return Err(DemError::InvalidSetup(format!("group {group} ({}) is not prescribed", g.name)));
        }
        g.velocity = velocity;
        g.angular_velocity = angular_velocity;
        Ok(())
    }

    /// Total contact force and torque (about its centre) on a group at the last force pass.
    pub fn group_load(&self, group: GroupId) -> Load {
        let g = &self.groups[group as usize];
        Load { force: g.force, torque: g.torque }
    }

    /// Indices of a group's spheres (valid until the next step).
    pub fn group_members(&self, group: GroupId) -> &[u32] {
        &self.group_members[group as usize]
    }
}

impl Simulation {
    /// Adds a sphere; returns its current index. Errors name the bad field.
    pub fn add_particle(&mut self, s: ParticleSpec) -> Result<usize, DemError> {
        check_range("particle.radius", s.radius, 0.0, f64::INFINITY, true, true)?;
        for k in 0..3 {
            check_range("particle.position", s.position[k], f64::NEG_INFINITY, f64::INFINITY, true, true)?;
            check_range("particle.velocity", s.velocity[k], f64::NEG_INFINITY, f64::INFINITY, true, true)?;
            check_range("particle.spin", s.spin[k], f64::NEG_INFINITY, f64::INFINITY, true, true)?;
        }
        let sp = self.cfg.species.get(s.species as usize).ok_or_else(|| {
            DemError::InvalidSetup(format!("particle.species = {} does not exist", s.species))
        })?;
        if s.group as usize >= self.groups.len() {
            return Err(DemError::InvalidSetup(format!("particle.group = {} does not exist", s.group)));
        }
        let rho = s.density.unwrap_or(sp.density);
        check_range("particle.density", rho, 0.0, f64::INFINITY, true, true)?;
        let id = match s.id {
            Some(id) => id,
            None => self.next_id,
        };
        if id > MAX_PARTICLE_ID {
            // The id → index table has one entry per id up to the largest.
            return Err(DemError::OutOfRange {
                field: "particle.id".into(),
                value: id as f64,
                expected: format!("[0, {MAX_PARTICLE_ID}]"),
            });
        }
        if id as usize >= self.id_index.len() {
            self.id_index.resize(id as usize + 1, u32::MAX);
        }
        if self.id_index[id as usize] != u32::MAX {
            return Err(DemError::InvalidSetup(format!("particle.id = {id} is used twice")));
        }
        self.next_id = self.next_id.max(id + 1);
        let mass = rho * 4.0 / 3.0 * std::f64::consts::PI * s.radius.powi(3);
        let p = &mut self.particles;
        let k = p.len();
        p.id.push(id);
        p.body.push(id);
        p.group.push(s.group);
        p.species.push(s.species);
        p.radius.push(s.radius);
        p.mass.push(mass);
        p.inv_mass.push(1.0 / mass);
        p.inv_inertia.push(1.0 / (0.4 * mass * s.radius * s.radius));
        p.position.push(s.position);
        p.velocity.push(s.velocity);
        p.spin.push(s.spin);
        p.force.push([0.0; 3]);
        p.torque.push([0.0; 3]);
        self.id_index[id as usize] = k as u32;
        let free = self.groups[s.group as usize].motion == Motion::Free;
        self.free.push(free);
        self.single.push(free);
        self.clump_of.push(NO_BODY);
        self.member_slot.push(NO_BODY);
        self.eff_inv_mass.push(if free { 1.0 / mass } else { 0.0 });
        self.group_members[s.group as usize].push(k as u32);
        self.list_valid = false;
        self.forces_valid = false;
        Ok(k)
    }

    /// Changes the radius of sphere `index` (mass and inertia follow at its current density),
    /// e.g. to grow a loose random packing into a dense one as PFC3D's `ini rad mult` does.
    /// Refused for a member of a clump (its clump's mass properties would no longer hold).
    pub fn set_radius(&mut self, index: usize, radius: f64) -> Result<(), DemError> {
        check_range("particle.radius", radius, 0.0, f64::INFINITY, true, true)?;
        self.refuse_member(index, "its radius cannot change")?;
        let p = &mut self.particles;
        let old = p.radius[index];
        let mass = p.mass[index] * (radius / old).powi(3);
        p.radius[index] = radius;
        p.mass[index] = mass;
        p.inv_mass[index] = 1.0 / mass;
        p.inv_inertia[index] = 1.0 / (0.4 * mass * radius * radius);
        if self.free[index] {
            self.eff_inv_mass[index] = 1.0 / mass;
        }
        self.list_valid = false;
        self.forces_valid = false;
        Ok(())
    }

    /// Current index of the sphere with stable id `id`.
    pub fn index_of(&self, id: u32) -> Option<usize> {
        self.id_index.get(id as usize).copied().filter(|&k| k != u32::MAX).map(|k| k as usize)
    }

    /// Moves a sphere into another group (a clump member only into a free group: a clump
    /// moves as one body).
    pub fn set_particle_group(&mut self, index: usize, group: GroupId) -> Result<(), DemError> {
        if group as usize >= self.groups.len() {
            return Err(DemError::InvalidSetup(format!("group {group} does not exist")));
        }
        if self.groups[group as usize].motion != Motion::Free {
            self.refuse_member(index, "it cannot join a prescribed group")?;
        }
        self.particles.group[index] = group;
        self.refresh_group_tables();
        self.list_valid = false;
        self.forces_valid = false;
        Ok(())
    }

    fn refresh_group_tables(&mut self) {
        let p = &self.particles;
        self.free = p.group.iter().map(|&g| self.groups[g as usize].motion == Motion::Free).collect();
        self.eff_inv_mass =
            p.inv_mass.iter().zip(&self.free).map(|(&im, &f)| if f { im } else { 0.0 }).collect();
        for m in &mut self.group_members {
            m.clear();
        }
        for (k, &g) in p.group.iter().enumerate() {
            self.group_members[g as usize].push(k as u32);
        }
        for (k, &id) in p.id.iter().enumerate() {
            self.id_index[id as usize] = k as u32;
        }
        self.refresh_clump_tables();
    }

    fn refuse_member(&self, index: usize, what: &str) -> Result<(), DemError> {
        match self.clump_of.get(index) {
            Some(&b) if b != NO_BODY => Err(DemError::InvalidSetup(format!(
                "sphere id {} is a member of clump id {}: {what}",
                self.particles.id[index], self.bodies.id[b as usize]
            ))),
            _ => Ok(()),
        }
    }

    /// Sets the body acceleration g (m/s², each component within ±[`MAX_GRAVITY`]), e.g. to
    /// tilt gravity to (g sin θ, 0, −g cos θ) for an inclined flow after settling (thesis
    /// Sec. 3.4.1). Forces already computed stay valid: gravity enters in the kick only.
    pub fn set_gravity(&mut self, gravity: Vec3) -> Result<(), DemError> {
        for (k, &g) in gravity.iter().enumerate() {
            check_range(&format!("gravity[{k}]"), g, -MAX_GRAVITY, MAX_GRAVITY, false, false)?;
        }
        self.cfg.gravity = gravity;
        Ok(())
    }

    /// Time step Δt, s.
    pub fn time_step(&self) -> f64 {
        self.dt
    }

    /// Sets the time step Δt (s, > 0).
    pub fn set_time_step(&mut self, dt: f64) -> Result<(), DemError> {
        check_range("time_step", dt, 0.0, f64::INFINITY, true, true)?;
        self.dt = dt;
        Ok(())
    }

    /// Sets an explicit time step from a config key `field` (e.g. `run.time_step`), refused
    /// above [`Simulation::critical_time_step`] unless `allow_above_critical` (the contacts are
    /// then not resolved and the run blows up); the error names the key, the critical step and
    /// `safety_factor_key`, the config's alternative.
    pub fn set_explicit_time_step(
        &mut self,
        dt: f64,
        allow_above_critical: bool,
        field: &str,
        safety_factor_key: &str,
    ) -> Result<(), DemError> {
        check_range(field, dt, 0.0, f64::INFINITY, true, true)?;
        let critical = self.critical_time_step();
        if dt > critical && !allow_above_critical {
            let section = field.rsplit_once('.').map_or("", |(s, _)| s);
            return Err(DemError::OutOfRange {
                field: field.into(),
                value: dt,
                expected: format!(
                    "at most the critical time step {critical:.4e} s of these particles and this contact law \
                     (use {safety_factor_key}, or allow it with {section}.allow_large_time_step = true, \
                     the CLI's --allow-large-time-step)"
                ),
            });
        }
        self.set_time_step(dt)
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Steps taken.
    pub fn step_count(&self) -> u64 {
        self.step
    }

    /// Neighbour-list rebuilds so far.
    pub fn rebuild_count(&self) -> u64 {
        self.rebuilds
    }

    /// Critical time step: for Hertz-Mindlin the Rayleigh step min πR√(ρ/G)/(0.1631ν + 0.8766)
    /// (Li et al. 2005, Powder Technol.; the usual DEM estimate), for Hooke the collision time
    /// π/√(kn/m_min) (the free spring period's half). Multiply by a safety factor (App. A.1: 0.25).
    pub fn critical_time_step(&self) -> f64 {
        let p = &self.particles;
        match &self.cfg.contact {
            ContactModel::HertzMindlin { .. } => {
                let mut t = f64::INFINITY;
                for k in 0..p.len() {
                    let m = &self.cfg.species[p.species[k] as usize];
                    let rho = match self.clump_of[k] {
                        NO_BODY => p.mass[k] / (4.0 / 3.0 * std::f64::consts::PI * p.radius[k].powi(3)),
                        b => self.bodies.mass[b as usize] / self.bodies.volume[b as usize],
                    };
                    let tr = std::f64::consts::PI * p.radius[k] * (rho / m.shear_modulus()).sqrt()
                        / (0.1631 * m.poisson_ratio + 0.8766);
                    t = t.min(tr);
                }
                t
            }
            ContactModel::Hooke(h) => {
                let mmin = (0..p.len()).map(|k| self.contact_mass(k)).fold(f64::INFINITY, f64::min);
                std::f64::consts::PI * (mmin / h.kn).sqrt()
            }
        }
    }

    /// Sets Δt = `safety_factor` × [`Simulation::critical_time_step`].
    pub fn set_time_step_from_safety_factor(&mut self, safety_factor: f64) -> Result<f64, DemError> {
        check_range("safety_factor", safety_factor, 0.0, 1.0, true, false)?;
        if self.particles.is_empty() {
            return Err(DemError::InvalidSetup("the critical time step needs particles".into()));
        }
        let dt = safety_factor * self.critical_time_step();
        self.set_time_step(dt)?;
        Ok(dt)
    }

    /// Advances `n` steps.
    pub fn run(&mut self, n: u64) -> Result<(), DemError> {
        for _ in 0..n {
            self.step()?;
        }
        Ok(())
    }

    /// Advances one step (see the module documentation for the order of operations).
    pub fn step(&mut self) -> Result<(), DemError> {
        if self.dt.is_nan() || self.dt <= 0.0 {
            return Err(DemError::InvalidSetup("time_step must be set (> 0) before stepping".into()));
        }
        if !self.forces_valid {
            self.setup()?;
        }
        let dt = self.dt;
        let h = 0.5 * dt;
        let g = self.cfg.gravity;
        // Half kick + drift, fused with the largest displacement since the last list build.
        let p = &mut self.particles;
        let valid = self.list_valid && self.ref_positions.len() == p.len();
        let cols = DriftCols {
            v: &mut p.velocity,
            w: &mut p.spin,
            x: &mut p.position,
            f: &p.force,
            t: &p.torque,
            im: &p.inv_mass,
            ii: &p.inv_inertia,
            free: &self.single,
            geo: &mut self.geo,
            kin: &mut self.kin,
            refs: if valid { Some(&self.ref_positions) } else { None },
        };
        let clock = Stopwatch::start();
        let disp = par_split(cols, 4096, &|c: DriftCols<'_>| c.run(h, dt, g), Displacements::merge);
        self.drift_bodies(h, dt, g);
        self.move_prescribed(dt);
        for w in &mut self.walls {
            w.advance(dt);
        }
        clock.stop(Pass::KickDrift, self.particles.len());
        if self.needs_rebuild(self.displacements(disp)) {
            timed(Pass::Rebuild, 1, || {
                self.rebuild(true);
                self.pack_all();
            });
        }
        self.force_pass(dt, Some((h, g)));
        timed(Pass::Finish, 0, || {
            self.finish_bodies(Some((h, g)));
            self.record_loads();
        });
        self.time += dt;
        self.step += 1;
        if self.step.is_multiple_of(HEALTH_CHECK_INTERVAL) {
            self.check_health()?;
        }
        Ok(())
    }

    /// Builds the lists and computes the forces of the current state (without history
    /// increments), as LAMMPS's `setup` does. Called automatically by the first step; does
    /// nothing when the forces are already known (after a step, or in a restored checkpoint,
    /// which must continue exactly as saved).
    pub fn setup(&mut self) -> Result<(), DemError> {
        if self.forces_valid && self.list_valid {
            return Ok(());
        }
        self.check_box()?;
        if !self.list_valid {
            // A restored checkpoint arrives with a valid list, so sorting here never reorders
            // a restored run.
            self.rebuild(true);
        }
        self.pack_all();
        self.force_pass(0.0, None);
        self.finish_bodies(None);
        self.record_loads();
        self.forces_valid = true;
        Ok(())
    }

    fn check_box(&self) -> Result<(), DemError> {
        let rmax = self.particles.radius.iter().cloned().fold(0.0, f64::max);
        let cut = 2.0 * rmax + self.cfg.skin;
        let l = self.cfg.domain.lengths();
        for (k, &lk) in l.iter().enumerate() {
            if self.cfg.domain.periodic[k] && lk < 2.0 * cut {
                return Err(DemError::InvalidSetup(format!(
                    "periodic box length along axis {k} = {} m is shorter than twice the cut-off 2(2 R_max + skin) = {} m",
                    lk,
                    2.0 * cut
                )));
            }
        }
        Ok(())
    }
}
