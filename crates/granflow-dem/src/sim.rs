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

use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::contact::{
    ContactKernel, ContactModel, LawTable, PackedInput, PackedKernel, PairInput, PairOutput, WallContactSpec,
};
use crate::domain::Domain;
use crate::error::{DemError, check_range};
use crate::group::{Group, GroupId, Load, Motion};
use crate::lanes::{F2, F4, Lanes, VL, cross_l, unpack};
use crate::material::Material;
use crate::neighbor;
use crate::particles::{ParticleSpec, Particles};
use crate::vec3::{Vec3, add, axpy, cross, dot, norm2, rotate, scale, sub};
use crate::wall::PlaneWall;

/// State bit: the pair is in contact.
const IN_CONTACT: u8 = 1;
/// State bit: the contact slid this step.
const SLIDING: u8 = 2;

/// (x, y, z, R) of one sphere, aligned so that it never straddles two cache lines.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(32))]
struct Geo([f64; 4]);

/// Eight numbers in exactly one 64-byte cache line.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(64))]
struct Line([f64; 8]);

/// A sphere's sums in the force pass: force (3) and Σ n × Ft (3). Six numbers, not padded to
/// a cache line: the sums are a pass over memory of their own (zeroed, filled, read), and
/// 48 bytes instead of 64 a sphere is a quarter less of it.
#[derive(Clone, Copy, Debug, Default)]
struct Acc([f64; 6]);

/// Slots keyed by their history key, sorted.
type KeyedSlots = Vec<(u64, Slot)>;

/// Per-pair slot written by the force pass (one writer per slot).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub(crate) struct Slot {
    /// Contact history (law specific), in `a`'s frame.
    pub hist: Vec3,
    /// Force on `a`, N.
    pub force: Vec3,
    /// n × Ft, N (torque on a sphere = its radius × this). Kept for wall contacts only: the
    /// pair list does not store it (the force pass adds it to the spheres' sums directly and
    /// nothing reads it later), so pair slots carry zero.
    pub cross: Vec3,
    /// Total normal force, N.
    pub normal_force: f64,
    /// State bits.
    pub state: u8,
}

/// What the force pass keeps of a pair in contact: its history and its outputs, in one
/// 64-byte cache line, so that a contact touches one line of the pair data (the pass is bound
/// by memory traffic; separate columns cost three or four lines per contact).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(64))]
struct PairRec {
    /// Contact history (law specific), in `a`'s frame.
    hist: Vec3,
    /// Force on `a`, N.
    force: Vec3,
    /// Total normal force, N.
    normal_force: f64,
}

/// The Verlet pair list with its per-pair outputs, as parallel columns so that the force pass
/// touches only what it needs: pairs out of contact read the geometry and their state byte
/// only; pairs in contact also their record.
#[derive(Clone, Debug, Default)]
struct PairList {
    a: Vec<u32>,
    b: Vec<u32>,
    shift: Vec<u8>,
    state: Vec<u8>,
    rec: Vec<PairRec>,
    /// First pair of each particle as `a` (pairs are sorted by `a`); n + 1 entries.
    a_start: Vec<u32>,
}

impl PairList {
    fn len(&self) -> usize {
        self.a.len()
    }

    /// Pair `k`'s slot. A pair out of contact (state 0) has the default slot whatever its
    /// record holds: records are not cleared when a contact opens or a list is rebuilt (that
    /// cost a pass over every record), the state byte says whether one is meaningful.
    fn slot(&self, k: usize) -> Slot {
        if self.state[k] == 0 {
            return Slot::default();
        }
        let r = &self.rec[k];
        Slot {
            hist: r.hist,
            force: r.force,
            cross: [0.0; 3],
            normal_force: r.normal_force,
            state: self.state[k],
        }
    }

    fn set_slot(&mut self, k: usize, s: &Slot) {
        self.rec[k] = PairRec { hist: s.hist, force: s.force, normal_force: s.normal_force };
        self.state[k] = s.state;
    }

    /// Marks `n` pairs out of contact, reusing the columns' memory (the records keep
    /// whatever they held: see [`PairList::slot`]).
    fn reset_outputs(&mut self, n: usize) {
        self.state.clear();
        self.state.resize(n, 0);
        self.rec.resize(n, PairRec::default());
    }

    /// Index of the pair stored as (a, b), if any.
    #[inline]
    fn find(&self, a: u32, b: u32) -> Option<usize> {
        let (k0, k1) = (self.a_start[a as usize] as usize, self.a_start[a as usize + 1] as usize);
        self.b[k0..k1].iter().position(|&x| x == b).map(|j| k0 + j)
    }
}

#[derive(Clone, Debug, Default)]
struct WallList {
    p: Vec<u32>,
    w: Vec<u16>,
    slots: Vec<Slot>,
    /// First entry of each sphere (n + 1 entries; empty when there are no wall candidates).
    start: Vec<u32>,
}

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

/// One contact between two spheres, as seen from sphere `a`. For stress tensors
/// (Σ f ⊗ l / V), coordination numbers and sliding fractions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactView {
    /// Current index of `a` in the particle columns.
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

/// A DEM simulation of spheres.
#[derive(Clone, Debug)]
pub struct Simulation {
    cfg: SimConfig,
    law: LawTable,
    /// Sphere columns. Read freely; change positions/velocities only between steps (the engine
    /// notices moved particles through the skin check).
    pub particles: Particles,
    walls: Vec<PlaneWall>,
    wall_loads: Vec<Load>,
    groups: Vec<Group>,
    group_members: Vec<Vec<u32>>,
    free: Vec<bool>,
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
    wall_pairs: WallList,
    list_valid: bool,
    forces_valid: bool,
    id_index: Vec<u32>,
    /// Hot copies for the force pass, written where the columns change (drift, prescribed
    /// motion, rebuild): (x, y, z, R) and (vx, vy, vz, ωx, ωy, ωz, 1/m_eff, species).
    geo: Vec<Geo>,
    kin: Vec<Line>,
    /// Reused accumulator of the one-thread force scatter (force, n × Ft).
    scratch: Vec<Acc>,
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
            check_range(
                &format!("gravity[{k}]"),
                cfg.gravity[k],
                f64::NEG_INFINITY,
                f64::INFINITY,
                true,
                true,
            )?;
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
            wall_pairs: WallList::default(),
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

    /// Adds an infinite plane wall; returns its index.
    pub fn add_wall(&mut self, mut wall: PlaneWall) -> Result<usize, DemError> {
        let l = norm2(wall.normal).sqrt();
        if l.is_nan() || l <= 0.0 || !l.is_finite() {
            return Err(DemError::InvalidSetup("wall.normal must be a non-zero finite vector".into()));
        }
        check_range("wall.friction", wall.friction, 0.0, f64::INFINITY, false, true)?;
        wall.normal = scale(wall.normal, 1.0 / l);
        self.walls.push(wall);
        self.wall_loads.push(Load::default());
        self.rebuild_law()?;
        self.list_valid = false;
        self.forces_valid = false;
        Ok(self.walls.len() - 1)
    }

    /// The walls.
    pub fn walls(&self) -> &[PlaneWall] {
        &self.walls
    }

    /// Sets a wall's translation velocity.
    pub fn set_wall_velocity(&mut self, wall: usize, velocity: Vec3) {
        self.walls[wall].velocity = velocity;
    }

    /// Force (and torque about the wall point) that the spheres exerted on a wall at the last pass.
    pub fn wall_load(&self, wall: usize) -> Load {
        self.wall_loads[wall]
    }

    fn rebuild_law(&mut self) -> Result<(), DemError> {
        let specs: Vec<WallContactSpec> = self
            .walls
            .iter()
            .map(|w| WallContactSpec { material: w.material, friction: w.friction })
            .collect();
        self.law = LawTable::build(&self.cfg.contact, &self.cfg.species, &specs)?;
        Ok(())
    }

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
        self.eff_inv_mass.push(if free { 1.0 / mass } else { 0.0 });
        self.group_members[s.group as usize].push(k as u32);
        self.list_valid = false;
        self.forces_valid = false;
        Ok(k)
    }

    /// Changes the radius of sphere `index` (mass and inertia follow at its current density),
    /// e.g. to grow a loose random packing into a dense one as PFC3D's `ini rad mult` does.
    pub fn set_radius(&mut self, index: usize, radius: f64) -> Result<(), DemError> {
        check_range("particle.radius", radius, 0.0, f64::INFINITY, true, true)?;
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

    /// Moves a sphere into another group.
    pub fn set_particle_group(&mut self, index: usize, group: GroupId) -> Result<(), DemError> {
        if group as usize >= self.groups.len() {
            return Err(DemError::InvalidSetup(format!("group {group} does not exist")));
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
                    let rho = p.mass[k] / (4.0 / 3.0 * std::f64::consts::PI * p.radius[k].powi(3));
                    let tr = std::f64::consts::PI * p.radius[k] * (rho / m.shear_modulus()).sqrt()
                        / (0.1631 * m.poisson_ratio + 0.8766);
                    t = t.min(tr);
                }
                t
            }
            ContactModel::Hooke(h) => {
                let mmin = p.mass.iter().cloned().fold(f64::INFINITY, f64::min);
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
            free: &self.free,
            geo: &mut self.geo,
            kin: &mut self.kin,
            refs: if valid { Some(&self.ref_positions) } else { None },
        };
        let disp = par_split(cols, 4096, &|c: DriftCols<'_>| c.run(h, dt, g), Disp::merge);
        self.move_prescribed(dt);
        for w in &mut self.walls {
            w.point = axpy(w.point, dt, w.velocity);
        }
        if self.needs_rebuild(self.displacements(disp)) {
            self.rebuild(true);
            self.pack_all();
        }
        self.force_pass(dt, Some((h, g)));
        self.record_loads();
        self.time += dt;
        self.step += 1;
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

    fn move_prescribed(&mut self, dt: f64) {
        let domain = self.cfg.domain;
        for (gi, g) in self.groups.iter_mut().enumerate() {
            if g.motion != Motion::Prescribed {
                continue;
            }
            let v = g.velocity;
            let om = g.angular_velocity;
            if norm2(v) == 0.0
                && norm2(om) == 0.0
                && self.group_members[gi].iter().all(|&k| {
                    let k = k as usize;
                    self.particles.velocity[k] == [0.0; 3] && self.particles.spin[k] == [0.0; 3]
                })
            {
                // At rest and already at rest: nothing moves, the hot copies are current.
                continue;
            }
            let rotating = norm2(om) > 0.0;
            let c_old = g.center;
            g.center = axpy(g.center, dt, v);
            let p = &mut self.particles;
            for &k in &self.group_members[gi] {
                let k = k as usize;
                if rotating {
                    let arm = domain.minimum_image(sub(p.position[k], c_old));
                    let arm_new = rotate(arm, scale(om, dt));
                    p.position[k] = add(p.position[k], add(sub(arm_new, arm), scale(v, dt)));
                    p.velocity[k] = add(v, cross(om, arm_new));
                } else {
                    p.position[k] = axpy(p.position[k], dt, v);
                    p.velocity[k] = v;
                }
                p.spin[k] = om;
                let x = p.position[k];
                let u = p.velocity[k];
                self.geo[k] = Geo([x[0], x[1], x[2], p.radius[k]]);
                self.kin[k] = Line([u[0], u[1], u[2], om[0], om[1], om[2], 0.0, p.species[k] as f64]);
            }
        }
    }

    /// Refreshes the hot copies of every sphere (in place: no allocation).
    fn pack_all(&mut self) {
        let p = &self.particles;
        let n = p.len();
        self.geo.resize(n, Geo::default());
        self.kin.resize(n, Line::default());
        for (k, (g, l)) in self.geo.iter_mut().zip(self.kin.iter_mut()).enumerate() {
            let (x, v, w) = (p.position[k], p.velocity[k], p.spin[k]);
            *g = Geo([x[0], x[1], x[2], p.radius[k]]);
            *l = Line([v[0], v[1], v[2], w[0], w[1], w[2], self.eff_inv_mass[k], p.species[k] as f64]);
        }
    }

    /// The displacements since the last build of all spheres, given those of the free ones
    /// (the spheres of prescribed groups, usually few, are added here); `None` without a valid
    /// list.
    fn displacements(&self, free: Disp) -> Option<Disp> {
        if !self.list_valid || self.ref_positions.len() != self.particles.len() {
            return None;
        }
        let p = &self.particles;
        let mut d = free;
        for (gi, g) in self.groups.iter().enumerate() {
            if g.motion == Motion::Prescribed {
                for &k in &self.group_members[gi] {
                    let k = k as usize;
                    d.add(sub(p.position[k], self.ref_positions[k]));
                }
            }
        }
        Some(d)
    }

    /// Whether the lists may miss a contact. The pair list holds every pair closer than
    /// Ra + Rb + skin at the build, so it stays complete while no pair's separation can have
    /// shrunk by the skin: |u_a − u_b| ≤ skin for the displacements u since the build. Two
    /// bounds of |u_a − u_b| are used, the list is kept while either is ≤ skin: the sum of the
    /// two largest |u| (the classic half-skin rule is its special case), and the diagonal of
    /// the box bounding all u (small when the spheres move together, as in a chute, however
    /// far). A wall candidate list stays complete while the largest |u| plus the wall's travel
    /// is ≤ skin.
    fn needs_rebuild(&self, disp: Option<Disp>) -> bool {
        let Some(d) = disp else { return true };
        let skin = self.cfg.skin;
        let wmax = self
            .walls
            .iter()
            .zip(&self.wall_ref_points)
            .map(|(w, r)| norm2(sub(w.point, *r)).sqrt())
            .fold(0.0, f64::max);
        let largest = d.top[0].sqrt();
        if !self.walls.is_empty() && largest + wmax > skin {
            return true;
        }
        let pairs_by_top2 = largest + d.top[1].sqrt();
        let pairs_by_box = norm2(sub(d.hi, d.lo)).sqrt();
        pairs_by_top2 > skin && pairs_by_box > skin
    }

    /// Wraps, optionally re-sorts, and rebuilds the pair and wall lists, carrying the history.
    fn rebuild(&mut self, allow_sort: bool) {
        let domain = self.cfg.domain;
        self.particles.position.par_iter_mut().for_each(|x| *x = domain.wrap(*x));
        // Contact history of the old lists, taken before any re-sort changes the indices.
        let mut live = self.live_pairs();
        let walls_old = self.take_wall_history();
        if allow_sort && self.cfg.sort_interval > 0 {
            self.rebuilds_since_sort += 1;
            // Sort at the very first build too: input files often list spheres in no spatial order.
            if self.rebuilds_since_sort >= self.cfg.sort_interval || self.rebuilds == 0 {
                self.rebuilds_since_sort = 0;
                let order = self.spatial_sort();
                let mut inv = vec![0u32; order.len()];
                for (k, &o) in order.iter().enumerate() {
                    inv[o as usize] = k as u32;
                }
                for e in &mut live {
                    e.0 = inv[e.0 as usize];
                    e.1 = inv[e.1 as usize];
                }
            }
        }
        // The old list becomes the spare (read below for the history); the new one is built
        // in the spare's buffers, so that a rebuild allocates (and page-faults) nothing.
        std::mem::swap(&mut self.pairs, &mut self.spare);
        let mut positions = std::mem::take(&mut self.ref_positions);
        positions.clone_from(&self.particles.position);
        self.build_lists(&positions);
        self.transfer_pair_history(&live);
        self.apply_wall_history(&walls_old);
        self.ref_positions = positions;
        self.wall_ref_points = self.walls.iter().map(|w| w.point).collect();
        self.list_valid = true;
        self.rebuilds += 1;
    }

    /// Re-sorts the columns along a Morton curve; returns `order` (new index k held old index
    /// `order[k]`).
    fn spatial_sort(&mut self) -> Vec<u32> {
        let rmax = self.particles.radius.iter().cloned().fold(0.0, f64::max);
        let grid =
            neighbor::CellGrid::new(&self.cfg.domain, &self.particles.position, 2.0 * rmax + self.cfg.skin);
        let keys: Vec<u64> = self.particles.position.iter().map(|x| grid.morton_key(x)).collect();
        let mut order: Vec<u32> = (0..keys.len() as u32).collect();
        order.sort_by_key(|&k| keys[k as usize]); // stable: ties keep index order
        self.particles.permute(&order);
        self.refresh_group_tables();
        order
    }

    /// The live pairs of the current list (those with a state: in contact at the last force
    /// pass) as (a, b, pair index), in pair order.
    fn live_pairs(&self) -> Vec<(u32, u32, u32)> {
        let pl = &self.pairs;
        (0..pl.len()).filter(|&k| pl.state[k] != 0).map(|k| (pl.a[k], pl.b[k], k as u32)).collect()
    }

    /// The live wall contacts keyed by (sphere id, wall index), sorted.
    fn take_wall_history(&self) -> KeyedSlots {
        let ids = &self.particles.id;
        let mut wh: Vec<(u64, Slot)> = self
            .wall_pairs
            .p
            .iter()
            .zip(&self.wall_pairs.w)
            .zip(&self.wall_pairs.slots)
            .filter(|(_, s)| s.state & IN_CONTACT != 0 || s.hist != [0.0; 3])
            .map(|((&p, &w), s)| (pair_key(ids[p as usize], w as u32), *s))
            .collect();
        wh.sort_unstable_by_key(|e| e.0);
        wh
    }

    /// Carries the slots of the old list's live pairs (`self.spare`; `live` holds their
    /// current indices and old pair index) to the same unordered pairs of the new list,
    /// flipped when the new list stores the pair the other way round. Only the live pairs are
    /// looked up (a fifth of the list), each among the few pairs of one sphere.
    fn transfer_pair_history(&mut self, live: &[(u32, u32, u32)]) {
        let (new, old) = (&mut self.pairs, &self.spare);
        for &(a, b, k) in live {
            let s = old.slot(k as usize);
            if let Some(j) = new.find(a, b) {
                new.set_slot(j, &s);
            } else if let Some(j) = new.find(b, a) {
                new.set_slot(j, &s.flipped());
            }
        }
    }

    fn apply_wall_history(&mut self, wh: &[(u64, Slot)]) {
        let ids = &self.particles.id;
        for k in 0..self.wall_pairs.p.len() {
            let key = pair_key(ids[self.wall_pairs.p[k] as usize], self.wall_pairs.w[k] as u32);
            if let Ok(pos) = wh.binary_search_by_key(&key, |e| e.0) {
                self.wall_pairs.slots[k] = wh[pos].1;
            }
        }
    }

    fn build_lists(&mut self, positions: &[Vec3]) {
        let p = &self.particles;
        let pl = &mut self.pairs;
        // The search fills the list's own columns (their capacity is reused).
        let mut found = neighbor::PairColumns {
            a: std::mem::take(&mut pl.a),
            b: std::mem::take(&mut pl.b),
            shift: std::mem::take(&mut pl.shift),
        };
        neighbor::find_pairs_into(
            &self.cfg.domain,
            positions,
            &p.radius,
            &self.free,
            self.cfg.skin,
            &mut found,
        );
        pl.a = found.a;
        pl.b = found.b;
        pl.shift = found.shift;
        pl.reset_outputs(pl.a.len());
        neighbor::pair_starts_into(p.len(), &pl.a, &mut pl.a_start);
        // Wall candidates: centre within R + skin of the plane (particle order, then wall order).
        let wl = &mut self.wall_pairs;
        wl.p.clear();
        wl.w.clear();
        for (k, x) in positions.iter().enumerate() {
            if !self.free[k] {
                continue;
            }
            for (wi, w) in self.walls.iter().enumerate() {
                let d = dot(sub(*x, w.point), w.normal);
                if d < p.radius[k] + self.cfg.skin {
                    wl.p.push(k as u32);
                    wl.w.push(wi as u16);
                }
            }
        }
        wl.slots = vec![Slot::default(); wl.p.len()];
        wl.start.clear();
        if !wl.p.is_empty() {
            wl.start.resize(p.len() + 1, 0);
            for &i in &wl.p {
                wl.start[i as usize + 1] += 1;
            }
            for k in 0..p.len() {
                wl.start[k + 1] += wl.start[k];
            }
        }
    }

    /// The force pass; with `kick = Some((h, g))` it ends with the second half kick of the
    /// free spheres (v += h (F/m + g), ω += h T/I), fused with writing their forces.
    fn force_pass(&mut self, dt: f64, kick: Option<(f64, Vec3)>) {
        // Take the table out for the pass (moving Vecs allocates nothing), dispatch once.
        let law = std::mem::replace(&mut self.law, LawTable::Hooke { pairs: Vec::new(), walls: Vec::new() });
        match &law {
            LawTable::Hertz { pairs, walls } => self.force_pass_with(pairs, walls, dt, kick),
            LawTable::Hooke { pairs, walls } => self.force_pass_with(pairs, walls, dt, kick),
        }
        self.law = law;
    }

    fn force_pass_with<K: PackedKernel>(
        &mut self,
        table: &[K],
        wtable: &[K],
        dt: f64,
        kick: Option<(f64, Vec3)>,
    ) {
        let n = self.particles.len();
        let nw = self.walls.len();
        let nchunks = n.div_ceil(CHUNK);
        let pl = &mut self.pairs;
        let ctx = PassCtx {
            geo: &self.geo,
            kin: &self.kin,
            table,
            ns: self.cfg.species.len(),
            dt,
            shifts: neighbor::shift_table(&self.cfg.domain),
            pa: &pl.a,
            pb: &pl.b,
            psh: &pl.shift,
            a_start: &pl.a_start,
        };
        // Phase 1: each chunk of particles computes its pairs (those whose `a` it holds) in
        // pair order and sums them into its own accumulators (force, n × Ft); a contribution
        // to a `b` of another chunk goes to the chunk's outbox, in pair order. Chunks never
        // write each other's data.
        let acc = &mut self.scratch;
        acc.resize(n, Acc::default());
        self.outbox.resize_with(nchunks, ChunkBufs::default);
        let cols = PairCols { state: &mut pl.state, rec: &mut pl.rec };
        ctx.chunks(0, nchunks, cols, acc, &mut self.outbox);
        // Phase 2: the outboxes in chunk order, i.e. every cross-chunk contribution in pair
        // order (few: the pairs across chunk borders that touch). The chunks are fixed (never
        // derived from the thread count), so every sum is formed in the same order for any
        // number of threads: results are bit-identical.
        for ob in &self.outbox {
            for e in &ob.cross {
                let a = &mut acc[e.b as usize].0;
                for c in 0..3 {
                    a[c] -= e.v[c];
                    a[c + 3] += e.v[c + 3];
                }
            }
        }
        // Wall contacts, in fixed order (their forces are added per sphere below).
        let wl = &mut self.wall_pairs;
        for load in &mut self.wall_loads {
            *load = Load::default();
        }
        let p = &self.particles;
        for k in 0..wl.p.len() {
            let i = wl.p[k] as usize;
            let w = &self.walls[wl.w[k] as usize];
            let x = p.position[i];
            let dist = dot(sub(x, w.point), w.normal);
            let ri = p.radius[i];
            let slot = &mut wl.slots[k];
            if dist >= ri {
                *slot = Slot::default();
                continue;
            }
            let n = scale(w.normal, -1.0);
            let om = p.spin[i];
            let vrel = sub(add(p.velocity[i], cross(scale(om, ri), n)), w.velocity);
            let inp = PairInput {
                normal: n,
                overlap: ri - dist,
                relative_velocity: vrel,
                effective_radius: ri,
                effective_mass: p.mass[i],
            };
            let c = &wtable[p.species[i] as usize * nw + wl.w[k] as usize];
            let out = c.evaluate(&inp, &mut slot.hist, dt);
            slot.force = out.force;
            slot.cross = cross(n, out.tangential);
            slot.normal_force = out.normal_force;
            slot.state = IN_CONTACT | if out.sliding { SLIDING } else { 0 };
            let wlk = &mut self.wall_loads[wl.w[k] as usize];
            wlk.force = sub(wlk.force, out.force);
            // Torque about the wall point of the reaction at the contact point.
            let cp = axpy(x, dist, n);
            let arm = self.cfg.domain.minimum_image(sub(cp, w.point));
            wlk.torque = sub(wlk.torque, cross(arm, out.force));
        }
        // Phase 3, per sphere: pair sum, then its wall contacts in list order; optionally the
        // second half kick.
        let p = &mut self.particles;
        let cols = FinishCols {
            force: &mut p.force,
            torque: &mut p.torque,
            v: &mut p.velocity,
            w: &mut p.spin,
            acc,
            radius: &p.radius,
            im: &p.inv_mass,
            ii: &p.inv_inertia,
            free: &self.free,
            lo: 0,
        };
        let walls = WallSums { start: &wl.start, slots: &wl.slots };
        par_split(cols, CHUNK, &|c: FinishCols<'_>| c.run(&walls, kick), |(), ()| ());
    }

    fn record_loads(&mut self) {
        let p = &self.particles;
        for (gi, g) in self.groups.iter_mut().enumerate() {
            if g.motion == Motion::Free && gi == 0 {
                continue;
            }
            let mut f = [0.0; 3];
            let mut t = [0.0; 3];
            for &k in &self.group_members[gi] {
                let k = k as usize;
                f = add(f, p.force[k]);
                let arm = self.cfg.domain.minimum_image(sub(p.position[k], g.center));
                t = add(t, add(cross(arm, p.force[k]), p.torque[k]));
            }
            g.force = f;
            g.torque = t;
        }
    }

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
            let dist = dot(sub(p.position[i], w.point), w.normal);
            let s = &wl.slots[k];
            let overlap = p.radius[i] - dist;
            let entry = p.species[i] as usize * self.walls.len() + wl.w[k] as usize;
            WallContactView {
                index: i,
                id: p.id[i],
                wall: wl.w[k] as usize,
                branch: scale(w.normal, -dist),
                overlap,
                force: s.force,
                normal_force: s.normal_force,
                normal_stiffness: self.pair_stiffness(entry, p.radius[i], overlap, true),
                sliding: s.state & SLIDING != 0,
            }
        })
    }

    fn pair_stiffness(&self, entry: usize, effective_radius: f64, overlap: f64, wall: bool) -> f64 {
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
            if self.free[k] {
                ke += 0.5 * p.mass[k] * norm2(p.velocity[k]);
                kr += 0.5 * norm2(p.spin[k]) / p.inv_inertia[k];
            }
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

    /// Total linear momentum of the free spheres, kg m/s.
    pub fn momentum(&self) -> Vec3 {
        let p = &self.particles;
        let mut m = [0.0; 3];
        for k in 0..p.len() {
            if self.free[k] {
                m = axpy(m, p.mass[k], p.velocity[k]);
            }
        }
        m
    }

    /// True when sphere `index` is integrated (its group is free).
    pub fn is_free(&self, index: usize) -> bool {
        self.free[index]
    }
}

/// Half kick of one free sphere (velocity Verlet): v += h (F/m + g), ω += h T/I.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn half_kick(v: &mut Vec3, w: &mut Vec3, f: Vec3, t: Vec3, im: f64, ii: f64, h: f64, g: Vec3) {
    *v = [v[0] + h * (f[0] * im + g[0]), v[1] + h * (f[1] * im + g[1]), v[2] + h * (f[2] * im + g[2])];
    *w = axpy(*w, h * ii, t);
}

/// A set of column slices over one contiguous range of particles (or pairs) that can be cut
/// in two, for splitting a loop over rayon's threads without allocating.
trait Split: Sized + Send {
    fn len(&self) -> usize;
    fn split_at(self, mid: usize) -> (Self, Self);
}

/// Runs `f` on `s`, cut into halves down to pieces of about `min` elements and run in
/// parallel; `join` combines the results (it must not depend on how `s` was cut, e.g. a
/// maximum or nothing). With one thread, one call on the whole range.
fn par_split<S: Split, R: Send>(s: S, min: usize, f: &(impl Fn(S) -> R + Sync), join: fn(R, R) -> R) -> R {
    if s.len() <= min || rayon::current_num_threads() == 1 {
        return f(s);
    }
    let mid = s.len() / 2;
    let (l, r) = s.split_at(mid);
    let (a, b) = rayon::join(|| par_split(l, min, f, join), || par_split(r, min, f, join));
    join(a, b)
}

/// Summary of the displacements u of a set of spheres since the last list build.
#[derive(Clone, Copy, Debug)]
struct Disp {
    /// The two largest |u|², largest first.
    top: [f64; 2],
    /// Componentwise minimum and maximum of u.
    lo: Vec3,
    hi: Vec3,
}

impl Default for Disp {
    fn default() -> Self {
        Self { top: [0.0; 2], lo: [f64::INFINITY; 3], hi: [f64::NEG_INFINITY; 3] }
    }
}

impl Disp {
    #[inline(always)]
    fn add(&mut self, u: Vec3) {
        let u2 = norm2(u);
        if u2 > self.top[1] {
            if u2 > self.top[0] {
                self.top = [u2, self.top[0]];
            } else {
                self.top[1] = u2;
            }
        }
        for ((lo, hi), &x) in self.lo.iter_mut().zip(&mut self.hi).zip(&u) {
            *lo = lo.min(x);
            *hi = hi.max(x);
        }
    }

    /// The summary of the union (independent of how the set was split).
    fn merge(a: Disp, b: Disp) -> Disp {
        let top = [a.top[0].max(b.top[0]), a.top[0].min(b.top[0]).max(a.top[1].max(b.top[1]))];
        let mut lo = a.lo;
        let mut hi = a.hi;
        for c in 0..3 {
            lo[c] = lo[c].min(b.lo[c]);
            hi[c] = hi[c].max(b.hi[c]);
        }
        Disp { top, lo, hi }
    }
}

/// What the first half kick and the drift touch.
struct DriftCols<'a> {
    v: &'a mut [Vec3],
    w: &'a mut [Vec3],
    x: &'a mut [Vec3],
    f: &'a [Vec3],
    t: &'a [Vec3],
    im: &'a [f64],
    ii: &'a [f64],
    free: &'a [bool],
    geo: &'a mut [Geo],
    kin: &'a mut [Line],
    /// Positions at the last list build (`None`: no valid list).
    refs: Option<&'a [Vec3]>,
}

impl Split for DriftCols<'_> {
    fn len(&self) -> usize {
        self.v.len()
    }

    fn split_at(self, mid: usize) -> (Self, Self) {
        let (v0, v1) = self.v.split_at_mut(mid);
        let (w0, w1) = self.w.split_at_mut(mid);
        let (x0, x1) = self.x.split_at_mut(mid);
        let (f0, f1) = self.f.split_at(mid);
        let (t0, t1) = self.t.split_at(mid);
        let (m0, m1) = self.im.split_at(mid);
        let (i0, i1) = self.ii.split_at(mid);
        let (r0, r1) = self.free.split_at(mid);
        let (g0, g1) = self.geo.split_at_mut(mid);
        let (k0, k1) = self.kin.split_at_mut(mid);
        let (e0, e1) = match self.refs {
            Some(r) => {
                let (a, b) = r.split_at(mid);
                (Some(a), Some(b))
            }
            None => (None, None),
        };
        (
            DriftCols {
                v: v0,
                w: w0,
                x: x0,
                f: f0,
                t: t0,
                im: m0,
                ii: i0,
                free: r0,
                geo: g0,
                kin: k0,
                refs: e0,
            },
            DriftCols {
                v: v1,
                w: w1,
                x: x1,
                f: f1,
                t: t1,
                im: m1,
                ii: i1,
                free: r1,
                geo: g1,
                kin: k1,
                refs: e1,
            },
        )
    }
}

impl DriftCols<'_> {
    /// Half kick and drift of the free spheres, refreshing their hot copies; returns their
    /// displacements since the last build (none without a valid list).
    fn run(self, h: f64, dt: f64, g: Vec3) -> Disp {
        let n = self.v.len();
        let (x, w, f, t, im, ii) = (self.x, self.w, self.f, self.t, self.im, self.ii);
        let (free, geo, kin) = (self.free, self.geo, self.kin);
        assert!(x.len() == n && w.len() == n && f.len() == n && t.len() == n && im.len() == n);
        assert!(ii.len() == n && free.len() == n && geo.len() == n && kin.len() == n);
        let mut disp = Disp::default();
        for (k, v) in self.v.iter_mut().enumerate() {
            if !free[k] {
                continue;
            }
            half_kick(v, &mut w[k], f[k], t[k], im[k], ii[k], h, g);
            let xk = axpy(x[k], dt, *v);
            x[k] = xk;
            let ge = &mut geo[k].0;
            ge[0] = xk[0];
            ge[1] = xk[1];
            ge[2] = xk[2];
            let ki = &mut kin[k].0;
            ki[..3].copy_from_slice(v);
            ki[3..6].copy_from_slice(&w[k]);
            if let Some(r) = self.refs {
                disp.add(sub(xk, r[k]));
            }
        }
        disp
    }
}

/// What the last phase of the force pass touches (spheres `lo ..`).
struct FinishCols<'a> {
    force: &'a mut [Vec3],
    torque: &'a mut [Vec3],
    v: &'a mut [Vec3],
    w: &'a mut [Vec3],
    acc: &'a [Acc],
    radius: &'a [f64],
    im: &'a [f64],
    ii: &'a [f64],
    free: &'a [bool],
    lo: usize,
}

/// The wall contacts of each sphere (a CSR over the wall list, which is in sphere order).
struct WallSums<'a> {
    start: &'a [u32],
    slots: &'a [Slot],
}

impl Split for FinishCols<'_> {
    fn len(&self) -> usize {
        self.force.len()
    }

    fn split_at(self, mid: usize) -> (Self, Self) {
        let (f0, f1) = self.force.split_at_mut(mid);
        let (t0, t1) = self.torque.split_at_mut(mid);
        let (v0, v1) = self.v.split_at_mut(mid);
        let (w0, w1) = self.w.split_at_mut(mid);
        let (a0, a1) = self.acc.split_at(mid);
        let (r0, r1) = self.radius.split_at(mid);
        let (m0, m1) = self.im.split_at(mid);
        let (i0, i1) = self.ii.split_at(mid);
        let (e0, e1) = self.free.split_at(mid);
        let lo = self.lo;
        (
            FinishCols {
                force: f0,
                torque: t0,
                v: v0,
                w: w0,
                acc: a0,
                radius: r0,
                im: m0,
                ii: i0,
                free: e0,
                lo,
            },
            FinishCols {
                force: f1,
                torque: t1,
                v: v1,
                w: w1,
                acc: a1,
                radius: r1,
                im: m1,
                ii: i1,
                free: e1,
                lo: lo + mid,
            },
        )
    }
}

impl FinishCols<'_> {
    fn run(self, walls: &WallSums<'_>, kick: Option<(f64, Vec3)>) {
        let n = self.force.len();
        let (torque, v, w, acc, radius) = (self.torque, self.v, self.w, self.acc, self.radius);
        let (im, ii, free) = (self.im, self.ii, self.free);
        assert!(torque.len() == n && v.len() == n && w.len() == n && acc.len() == n && radius.len() == n);
        assert!(im.len() == n && ii.len() == n && free.len() == n);
        for (k, f) in self.force.iter_mut().enumerate() {
            let a = &acc[k].0;
            let mut fk = [a[0], a[1], a[2]];
            let mut tk = scale([a[3], a[4], a[5]], radius[k]);
            if !walls.start.is_empty() {
                let i = self.lo + k;
                for s in &walls.slots[walls.start[i] as usize..walls.start[i + 1] as usize] {
                    if s.state & IN_CONTACT != 0 {
                        fk = add(fk, s.force);
                        tk = axpy(tk, radius[k], s.cross);
                    }
                }
            }
            *f = fk;
            torque[k] = tk;
            if let Some((h, g)) = kick
                && free[k]
            {
                half_kick(&mut v[k], &mut w[k], fk, tk, im[k], ii[k], h, g);
            }
        }
    }
}

/// Hints the CPU to fetch the cache line of `x` (no effect on results).
#[inline(always)]
fn prefetch<T>(x: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch is only a hint: it never faults, reads no value into the program and
    // cannot change its behaviour; `x` is a valid reference anyway.
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(x as *const T as *const i8);
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = x;
}

/// Particles per force-pass chunk. Fixed, never derived from the thread count: the chunks
/// define the order of every force sum (see `force_pass_with`).
const CHUNK: usize = 2048;

/// How many pairs ahead the distance sweep of the force pass prefetches partner positions.
const AHEAD: usize = 12;

/// How many contacts ahead the contact sweep prefetches partner kinematics and history.
const AHEAD2: usize = 8;

/// What the pair kernel reads in the force pass.
struct PassCtx<'a, K> {
    geo: &'a [Geo],
    kin: &'a [Line],
    table: &'a [K],
    ns: usize,
    dt: f64,
    shifts: [Vec3; 27],
    pa: &'a [u32],
    pb: &'a [u32],
    psh: &'a [u8],
    a_start: &'a [u32],
}

/// The per-pair output columns of a contiguous range of pairs.
struct PairCols<'a> {
    state: &'a mut [u8],
    rec: &'a mut [PairRec],
}

impl<'a> PairCols<'a> {
    fn split_at(self, mid: usize) -> (PairCols<'a>, PairCols<'a>) {
        let (s0, s1) = self.state.split_at_mut(mid);
        let (r0, r1) = self.rec.split_at_mut(mid);
        (PairCols { state: s0, rec: r0 }, PairCols { state: s1, rec: r1 })
    }
}

/// Reused buffers of one force-pass chunk.
#[derive(Clone, Debug, Default)]
struct ChunkBufs {
    /// Its contributions to spheres of other chunks, in pair order.
    cross: Vec<CrossEntry>,
    /// The touching pairs found by the distance sweep: (pair index in the chunk) << 32 | a.
    hits: Vec<u64>,
}

/// A contribution of a pair to a sphere `b` of another chunk: −(force on a), n × Ft.
#[derive(Clone, Copy, Debug)]
struct CrossEntry {
    b: u32,
    v: [f64; 6],
}

impl<K: PackedKernel> PassCtx<'_, K> {
    /// Runs chunks `c0 .. c1` (`cols` and `acc` cover exactly their pairs and particles),
    /// splitting the range in halves for rayon; the arithmetic of each chunk is the same
    /// however the halves are scheduled.
    fn chunks(&self, c0: usize, c1: usize, cols: PairCols<'_>, acc: &mut [Acc], outbox: &mut [ChunkBufs]) {
        match c1 - c0 {
            0 => {}
            1 => self.chunk(c0, cols, acc, &mut outbox[0]),
            len => {
                let mid = c0 + len / 2;
                let n = self.a_start.len() - 1;
                let p0 = self.a_start[c0 * CHUNK] as usize;
                let pm = self.a_start[(mid * CHUNK).min(n)] as usize;
                let (l, r) = cols.split_at(pm - p0);
                let (al, ar) = acc.split_at_mut((mid - c0) * CHUNK);
                let (ol, or) = outbox.split_at_mut(mid - c0);
                rayon::join(|| self.chunks(c0, mid, l, al, ol), || self.chunks(mid, c1, r, ar, or));
            }
        }
    }

    /// One chunk: particles `c·CHUNK ..` (`acc.len()` of them) and their pairs as `a`, in pair
    /// order. Each particle's accumulator receives, in pair order, the contributions of the
    /// chunk's pairs to it (as `a` or as `b`).
    ///
    /// Two sweeps: the first checks the distance of every pair and appends the touching ones
    /// to `bufs.hits` without a branch on the outcome (about one pair in five touches, in no
    /// pattern a branch predictor could learn); the second evaluates the touching pairs in
    /// the same (pair) order, so every sum is formed exactly as in a single sweep, while the
    /// long dependency chains of consecutive contacts (square roots, divisions) overlap
    /// instead of being cut by mispredicted branches.
    fn chunk(&self, c: usize, cols: PairCols<'_>, acc: &mut [Acc], bufs: &mut ChunkBufs) {
        let lo = c * CHUNK;
        let hi = lo + acc.len();
        let p0 = self.a_start[lo] as usize;
        let np = self.a_start[hi] as usize - p0;
        bufs.cross.clear();
        let hits = &mut bufs.hits;
        if hits.len() < np {
            hits.resize(np, 0);
        }
        for l in acc.iter_mut() {
            *l = Acc::default();
        }
        let PairCols { state, rec } = cols;
        assert!(state.len() == np && rec.len() == np);
        let pb = &self.pb[p0..p0 + np];
        let psh = &self.psh[p0..p0 + np];
        // Sweep 1: distances. `hits` receives (pair index in the chunk) << 32 | a.
        let nh = self.distance_sweep(lo, hi, p0, pb, psh, state, &mut hits[..np]);
        // Sweep 2: the touching pairs, in pair order, four (then two) at a time in lanes
        // (`PackedKernel`: exactly the bits of one at a time); their contributions are added
        // in pair order.
        let dt = self.dt;
        let mut h = 0;
        while h + 4 <= nh {
            self.contacts_packed::<F4, 4>(&hits[h..nh], state, rec, acc, lo, &mut bufs.cross);
            h += 4;
        }
        while h + 2 <= nh {
            self.contacts_packed::<F2, 2>(&hits[h..nh], state, rec, acc, lo, &mut bufs.cross);
            h += 2;
        }
        if h < nh {
            let e = hits[h];
            let (j, i) = ((e >> 32) as usize, (e & 0xffff_ffff) as usize);
            let b = pb[j] as usize;
            let (inp, c) = self.input(i, b, psh[j]);
            if state[j] == 0 {
                rec[j].hist = [0.0; 3];
            }
            let o = c.evaluate(&inp, &mut rec[j].hist, dt);
            let v = store(&inp, &o, &mut state[j], &mut rec[j]);
            accumulate(acc, lo, i, b, v, &mut bufs.cross);
        }
    }

    /// Sweep 1 of [`PassCtx::chunk`] over the pairs of spheres `lo .. hi` (`pb`, `psh`,
    /// `state` hold exactly those pairs, the first being pair `p0`): appends the touching
    /// pairs to `hits` as (pair index in the chunk) << 32 | a, zeroes the state of every pair
    /// out of contact, returns the number of hits. Kept out of line: the sweep runs over every
    /// pair of the list and is its own small loop.
    #[allow(clippy::too_many_arguments)]
    #[inline(never)]
    fn distance_sweep(
        &self,
        lo: usize,
        hi: usize,
        p0: usize,
        pb: &[u32],
        psh: &[u8],
        state: &mut [u8],
        hits: &mut [u64],
    ) -> usize {
        let geo = self.geo;
        let shifts = &self.shifts;
        let np = pb.len();
        let pa = &self.pa[p0..p0 + np];
        debug_assert!(self.a_start[lo] as usize == p0 && self.a_start[hi] as usize == p0 + np);
        let mut nh = 0;
        // One flat loop over the pairs (their `a` from its column), not a loop over the
        // spheres with an inner loop over their few pairs: the exit of that inner loop (after
        // 0 to 10 pairs, in no pattern) was a mispredicted branch for nearly every sphere.
        // Two pairs per iteration, in lanes (lane by lane the scalar arithmetic of `input`).
        let mut j = 0;
        while j + 2 <= np {
            for &bn in pb.get(j + AHEAD..j + AHEAD + 2).unwrap_or(&[]) {
                // Partners of pairs a few iterations ahead: their data arrive while these
                // pairs are checked (the sweep is bound by the latency of these loads).
                prefetch(&geo[bn as usize]);
            }
            let (a, b) = ([pa[j], pa[j + 1]], [pb[j], pb[j + 1]]);
            let (xa, xb) = (a.map(|a| &geo[a as usize].0), b.map(|b| &geo[b as usize].0));
            let sh = [&shifts[psh[j] as usize], &shifts[psh[j + 1] as usize]];
            let d: [F2; 3] = std::array::from_fn(|c| {
                F2::new(xb[0][c], xb[1][c]) + F2::new(sh[0][c], sh[1][c]) - F2::new(xa[0][c], xa[1][c])
            });
            let rsum = F2::new(xa[0][3], xa[1][3]) + F2::new(xb[0][3], xb[1][3]);
            let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            // r2 < rsum², as rsum² > r2 (false for NaN either way).
            let touching = (rsum * rsum).gt(r2).get();
            for k in 0..2 {
                // Written always, kept only when touching (the next write lands on it
                // otherwise): no branch on `touching`.
                hits[nh] = ((j + k) as u64) << 32 | a[k] as u64;
                nh += touching[k] as usize;
                // A pair out of contact has no state (a contact that just opened loses its
                // history; its record is left as it is, see `PairList::slot`).
                state[j + k] *= touching[k] as u8;
            }
            j += 2;
        }
        if j < np {
            let (a, b) = (pa[j], pb[j]);
            let (xa, xb) = (&geo[a as usize].0, &geo[b as usize].0);
            let sh = &shifts[psh[j] as usize];
            let d = [xb[0] + sh[0] - xa[0], xb[1] + sh[1] - xa[1], xb[2] + sh[2] - xa[2]];
            let rsum = xa[3] + xb[3];
            let touching = d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < rsum * rsum;
            hits[nh] = (j as u64) << 32 | a as u64;
            nh += touching as usize;
            state[j] *= touching as u8;
        }
        nh
    }

    /// Evaluates the first `N` contacts of `hits` (entries as in [`PassCtx::chunk`]) in lanes,
    /// stores their records and adds their contributions in pair order.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn contacts_packed<L: Lanes<N>, const N: usize>(
        &self,
        hits: &[u64],
        state: &mut [u8],
        rec: &mut [PairRec],
        acc: &mut [Acc],
        lo: usize,
        cross: &mut Vec<CrossEntry>,
    ) {
        let pb = &self.pb[self.a_start[lo] as usize..];
        let psh = &self.psh[self.a_start[lo] as usize..];
        for &e in hits.get(AHEAD2..AHEAD2 + N).unwrap_or(&[]) {
            // Partner kinematics and the pair's history of a contact a few ahead.
            let j = (e >> 32) as usize;
            prefetch(&self.kin[pb[j] as usize]);
            prefetch(&rec[j]);
        }
        let j: [usize; N] = std::array::from_fn(|k| (hits[k] >> 32) as usize);
        let i = std::array::from_fn(|k| (hits[k] & 0xffff_ffff) as usize);
        let b = j.map(|j| pb[j] as usize);
        let (inp, c) = self.input_packed::<L, N>(i, b, j.map(|j| psh[j]));
        // j is increasing (pair order): N disjoint records.
        let mut rest = rec;
        let mut base = 0;
        let recs: [&mut PairRec; N] = std::array::from_fn(|k| {
            let (r, tail) =
                std::mem::take(&mut rest)[j[k] - base..].split_first_mut().expect("hit in the chunk");
            rest = tail;
            base = j[k] + 1;
            r
        });
        // A new contact (no state) starts from zero history, whatever its record holds.
        let mut hist: [Vec3; N] =
            std::array::from_fn(|k| if state[j[k]] != 0 { recs[k].hist } else { [0.0; 3] });
        let o = K::evaluate_packed(c, &inp, hist.each_mut(), self.dt);
        let (f, cr) = (unpack::<L, N>(o.force), unpack::<L, N>(cross_l(inp.normal, o.tangential)));
        let fnt = o.normal_force.to_array();
        for (k, r) in recs.into_iter().enumerate() {
            *r = PairRec { hist: hist[k], force: f[k], normal_force: fnt[k] };
            state[j[k]] = IN_CONTACT | if o.sliding[k] { SLIDING } else { 0 };
            let v = [f[k][0], f[k][1], f[k][2], cr[k][0], cr[k][1], cr[k][2]];
            accumulate(acc, lo, i[k], b[k], v, cross);
        }
    }

    /// The kernel inputs of `N` touching pairs (`a[k]`, `b[k]`) with periodic images `shift[k]`
    /// of `b[k]`, in lanes, and their coefficients: lane by lane exactly the arithmetic of
    /// [`PassCtx::input`] (and so of the distance sweep).
    #[inline(always)]
    fn input_packed<L: Lanes<N>, const N: usize>(
        &self,
        a: [usize; N],
        b: [usize; N],
        shift: [u8; N],
    ) -> (PackedInput<L>, [&K; N]) {
        let (xa, xb) = (a.map(|a| &self.geo[a].0), b.map(|b| &self.geo[b].0));
        let sh = shift.map(|s| &self.shifts[s as usize]);
        let col = |x: &[&[f64; 4]; N], c: usize| L::from_array(x.map(|x| x[c]));
        let d: VL<L> = std::array::from_fn(|c| col(&xb, c) + L::from_array(sh.map(|s| s[c])) - col(&xa, c));
        let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        let (ra, rb) = (col(&xa, 3), col(&xb, 3));
        let rsum = ra + rb;
        let r = r2.sqrt();
        let inv = L::splat(1.0) / r;
        let n = [d[0] * inv, d[1] * inv, d[2] * inv];
        let (ka, kb) = (a.map(|a| &self.kin[a].0), b.map(|b| &self.kin[b].0));
        let kc = |x: &[&[f64; 8]; N], c: usize| L::from_array(x.map(|x| x[c]));
        let wsum: VL<L> = std::array::from_fn(|c| ra * kc(&ka, c + 3) + rb * kc(&kb, c + 3));
        let w = cross_l(wsum, n);
        let vrel: VL<L> = std::array::from_fn(|c| kc(&ka, c) - kc(&kb, c) + w[c]);
        let inp = PackedInput {
            normal: n,
            overlap: rsum - r,
            relative_velocity: vrel,
            effective_radius: ra * rb / rsum,
            effective_mass: L::splat(1.0) / (kc(&ka, 6) + kc(&kb, 6)),
        };
        let c = if self.ns == 1 {
            [&self.table[0]; N]
        } else {
            std::array::from_fn(|k| &self.table[ka[k][7] as usize * self.ns + kb[k][7] as usize])
        };
        (inp, c)
    }

    /// The kernel input of a touching pair (a, b) with periodic image `shift` of `b`, and
    /// its coefficients. The separation is formed with exactly the arithmetic of the distance
    /// sweep.
    #[inline(always)]
    fn input(&self, a: usize, b: usize, shift: u8) -> (PairInput, &K) {
        let (xa, xb) = (&self.geo[a].0, &self.geo[b].0);
        let sh = &self.shifts[shift as usize];
        let d = [xb[0] + sh[0] - xa[0], xb[1] + sh[1] - xa[1], xb[2] + sh[2] - xa[2]];
        let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        let (ra, rb) = (xa[3], xb[3]);
        let rsum = ra + rb;
        let r = r2.sqrt();
        let n = scale(d, 1.0 / r);
        let (ka, kb) = (&self.kin[a].0, &self.kin[b].0);
        let wsum = [ra * ka[3] + rb * kb[3], ra * ka[4] + rb * kb[4], ra * ka[5] + rb * kb[5]];
        let vrel = add([ka[0] - kb[0], ka[1] - kb[1], ka[2] - kb[2]], cross(wsum, n));
        let inp = PairInput {
            normal: n,
            overlap: rsum - r,
            relative_velocity: vrel,
            effective_radius: ra * rb / rsum,
            effective_mass: 1.0 / (ka[6] + kb[6]),
        };
        let c = if self.ns == 1 {
            &self.table[0]
        } else {
            &self.table[ka[7] as usize * self.ns + kb[7] as usize]
        };
        (inp, c)
    }
}

/// Stores a pair's outputs (force on `a`, normal force, state) and returns its contribution
/// to the sums: force on `a` and n × Ft.
#[inline(always)]
fn store(inp: &PairInput, o: &PairOutput, state: &mut u8, rec: &mut PairRec) -> [f64; 6] {
    let cr = cross(inp.normal, o.tangential);
    rec.force = o.force;
    rec.normal_force = o.normal_force;
    *state = IN_CONTACT | if o.sliding { SLIDING } else { 0 };
    [o.force[0], o.force[1], o.force[2], cr[0], cr[1], cr[2]]
}

/// Adds a pair's contribution `o` (force on `a`, n × Ft) to the accumulators of `a` and `b`
/// (chunk spheres from `lo`), or to the outbox when `b` is in another chunk.
#[inline(always)]
fn accumulate(acc: &mut [Acc], lo: usize, a: usize, b: usize, o: [f64; 6], outbox: &mut Vec<CrossEntry>) {
    let fa = &mut acc[a - lo].0;
    for c in 0..3 {
        fa[c] += o[c];
        fa[c + 3] += o[c + 3];
    }
    if let Some(fb) = acc.get_mut(b.wrapping_sub(lo)) {
        // `b` is in this chunk (b ≠ a: no sphere pairs with itself).
        let fb = &mut fb.0;
        for c in 0..3 {
            fb[c] -= o[c];
            fb[c + 3] += o[c + 3];
        }
    } else {
        outbox.push(CrossEntry { b: b as u32, v: o });
    }
}

impl Slot {
    /// The same contact seen from the other sphere: history and force change sign; n × Ft
    /// does not (both factors change sign); the normal force magnitude does not.
    fn flipped(mut self) -> Self {
        self.hist = [-self.hist[0], -self.hist[1], -self.hist[2]];
        self.force = [-self.force[0], -self.force[1], -self.force[2]];
        self
    }
}

/// History key of an ordered pair of stable ids (or of a sphere id and a wall index).
#[inline]
pub(crate) fn pair_key(a: u32, b: u32) -> u64 {
    ((a as u64) << 32) | b as u64
}

/// [`SimConfig`] in a non-self-describing-friendly shape (postcard cannot read internally
/// tagged enums such as [`ContactModel`]).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct SavedConfig {
    domain: Domain,
    species: Vec<Material>,
    hertz: Option<(crate::contact::HertzDamping, crate::material::Mixing)>,
    hooke: Option<crate::contact::HookeParams>,
    gravity: Vec3,
    skin: f64,
    sort_interval: u32,
}

impl From<&SimConfig> for SavedConfig {
    fn from(c: &SimConfig) -> Self {
        let (hertz, hooke) = match c.contact {
            ContactModel::HertzMindlin { damping, mixing } => (Some((damping, mixing)), None),
            ContactModel::Hooke(h) => (None, Some(h)),
        };
        Self {
            domain: c.domain,
            species: c.species.clone(),
            hertz,
            hooke,
            gravity: c.gravity,
            skin: c.skin,
            sort_interval: c.sort_interval,
        }
    }
}

impl SavedConfig {
    fn into_config(self) -> Result<SimConfig, DemError> {
        let contact = match (self.hertz, self.hooke) {
            (Some((damping, mixing)), None) => ContactModel::HertzMindlin { damping, mixing },
            (None, Some(h)) => ContactModel::Hooke(h),
            _ => return Err(DemError::Checkpoint("contact law missing".into())),
        };
        Ok(SimConfig {
            domain: self.domain,
            species: self.species,
            contact,
            gravity: self.gravity,
            skin: self.skin,
            sort_interval: self.sort_interval,
        })
    }
}

/// Everything a checkpoint holds (see [`crate::checkpoint`]).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct SavedState {
    pub cfg: SavedConfig,
    pub particles: Particles,
    pub walls: Vec<PlaneWall>,
    pub wall_loads: Vec<Load>,
    pub groups: Vec<Group>,
    pub dt: f64,
    pub time: f64,
    pub step: u64,
    pub next_id: u32,
    pub rebuilds: u64,
    pub rebuilds_since_sort: u32,
    pub ref_positions: Vec<Vec3>,
    pub wall_ref_points: Vec<Vec3>,
    pub pair_keys: Vec<u64>,
    pub pair_slots: Vec<Slot>,
    pub wall_keys: Vec<u64>,
    pub wall_slots: Vec<Slot>,
    pub list_valid: bool,
    pub forces_valid: bool,
    pub rng: Xoshiro256PlusPlus,
}

impl Simulation {
    pub(crate) fn save_state(&self) -> SavedState {
        let ids = &self.particles.id;
        SavedState {
            cfg: SavedConfig::from(&self.cfg),
            particles: self.particles.clone(),
            walls: self.walls.clone(),
            wall_loads: self.wall_loads.clone(),
            groups: self.groups.clone(),
            dt: self.dt,
            time: self.time,
            step: self.step,
            next_id: self.next_id,
            rebuilds: self.rebuilds,
            rebuilds_since_sort: self.rebuilds_since_sort,
            ref_positions: self.ref_positions.clone(),
            wall_ref_points: self.wall_ref_points.clone(),
            pair_keys: self
                .pairs
                .a
                .iter()
                .zip(&self.pairs.b)
                .map(|(&a, &b)| pair_key(ids[a as usize], ids[b as usize]))
                .collect(),
            pair_slots: (0..self.pairs.len()).map(|k| self.pairs.slot(k)).collect(),
            wall_keys: self
                .wall_pairs
                .p
                .iter()
                .zip(&self.wall_pairs.w)
                .map(|(&p, &w)| pair_key(ids[p as usize], w as u32))
                .collect(),
            wall_slots: self.wall_pairs.slots.clone(),
            list_valid: self.list_valid,
            forces_valid: self.forces_valid,
            rng: self.rng.clone(),
        }
    }

    pub(crate) fn from_saved(s: SavedState) -> Result<Self, DemError> {
        let mut sim = Simulation::new(s.cfg.into_config()?)?;
        sim.groups = s.groups;
        sim.group_members = vec![Vec::new(); sim.groups.len()];
        sim.walls = s.walls;
        sim.wall_loads = s.wall_loads;
        sim.rebuild_law()?;
        sim.particles = s.particles;
        let maxid = sim.particles.id.iter().cloned().max().unwrap_or(0);
        sim.id_index = vec![u32::MAX; maxid as usize + 1];
        sim.refresh_group_tables();
        sim.dt = s.dt;
        sim.time = s.time;
        sim.step = s.step;
        sim.next_id = s.next_id;
        sim.rebuilds = s.rebuilds;
        sim.rebuilds_since_sort = s.rebuilds_since_sort;
        sim.rng = s.rng;
        if s.list_valid {
            if s.ref_positions.len() != sim.particles.len() || s.wall_ref_points.len() != sim.walls.len() {
                return Err(DemError::Checkpoint("reference positions do not match the particles".into()));
            }
            // Rebuild exactly the list that was in use: from the positions it was built from.
            let cur_walls: Vec<Vec3> = sim.walls.iter().map(|w| w.point).collect();
            for (w, r) in sim.walls.iter_mut().zip(&s.wall_ref_points) {
                w.point = *r;
            }
            sim.build_lists(&s.ref_positions);
            for (w, c) in sim.walls.iter_mut().zip(cur_walls) {
                w.point = c;
            }
            let ids = &sim.particles.id;
            let keys: Vec<u64> = sim
                .pairs
                .a
                .iter()
                .zip(&sim.pairs.b)
                .map(|(&a, &b)| pair_key(ids[a as usize], ids[b as usize]))
                .collect();
            let wkeys: Vec<u64> = sim
                .wall_pairs
                .p
                .iter()
                .zip(&sim.wall_pairs.w)
                .map(|(&p, &w)| pair_key(ids[p as usize], w as u32))
                .collect();
            if keys != s.pair_keys || wkeys != s.wall_keys {
                return Err(DemError::Checkpoint(
                    "the rebuilt neighbour list differs from the saved one".into(),
                ));
            }
            for (k, slot) in s.pair_slots.iter().enumerate() {
                sim.pairs.set_slot(k, slot);
            }
            sim.wall_pairs.slots = s.wall_slots;
            sim.ref_positions = s.ref_positions;
            sim.wall_ref_points = s.wall_ref_points;
            sim.list_valid = true;
            sim.forces_valid = s.forces_valid;
        }
        sim.pack_all();
        Ok(sim)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::HookeParams;
    use rand::{RngExt, SeedableRng};

    /// A jittered, compressed lattice of 6912 spheres (four force-pass chunks) with two sizes,
    /// random velocities and spins, gravity and a floor wall: many contacts across chunk
    /// borders and with the wall.
    fn packed_box(law: ContactModel) -> Simulation {
        let (nx, ny, nz) = (24, 24, 12);
        let d = 0.04;
        let a = 0.97 * d;
        let domain = Domain {
            lo: [0.0; 3],
            hi: [nx as f64 * a, ny as f64 * a, 2.0 * nz as f64 * a],
            periodic: [true, true, false],
        };
        let mut material = Material::thesis_table_3_1();
        material.youngs_modulus = 5e6;
        let mut cfg = SimConfig::new(domain, material, d);
        cfg.contact = law;
        cfg.gravity = [1.0, 0.0, -9.81];
        let mut sim = Simulation::new(cfg).unwrap();
        sim.add_wall(PlaneWall::new([0.0; 3], [0.0, 0.0, 1.0], 0.4)).unwrap();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        for i in 0..nx {
            for j in 0..ny {
                for k in 0..nz {
                    let x = [i, j, k].map(|c| (c as f64 + 0.5) * a + 0.002 * (rng.random::<f64>() - 0.5));
                    let r = if (i + j + k) % 3 == 0 { 0.45 * d } else { 0.5 * d };
                    let mut s = ParticleSpec::new(x, r);
                    s.velocity = [0, 1, 2].map(|_| 0.5 * (rng.random::<f64>() - 0.5));
                    s.spin = [0, 1, 2].map(|_| 20.0 * (rng.random::<f64>() - 0.5));
                    sim.add_particle(s).unwrap();
                }
            }
        }
        sim.set_time_step_from_safety_factor(0.25).unwrap();
        sim
    }

    fn bits(sim: &Simulation) -> Vec<u64> {
        let p = &sim.particles;
        let mut order: Vec<usize> = (0..p.len()).collect();
        order.sort_by_key(|&k| p.id[k]);
        let mut v = Vec::new();
        for k in order {
            for c in [p.position[k], p.velocity[k], p.spin[k], p.force[k], p.torque[k]] {
                v.extend(c.iter().map(|x| x.to_bits()));
            }
        }
        v.extend(sim.wall_load(0).force.iter().chain(&sim.wall_load(0).torque).map(|x| x.to_bits()));
        v
    }

    /// The chunked force pass sums every force in an order fixed by the chunks, never by the
    /// threads: 1, 2 and 3 threads give the same bits, with contacts across chunk borders.
    #[test]
    fn chunked_force_pass_is_bit_identical_for_any_thread_count() {
        let hooke = ContactModel::Hooke(HookeParams {
            kn: 2e4,
            kt: None,
            gamma_n: 50.0,
            gamma_t: None,
            friction: 0.5,
            tangential_damping: true,
            limit_damping: false,
        });
        for law in [ContactModel::default(), hooke] {
            let run = |threads: usize| -> (Vec<u64>, usize, u64) {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
                pool.install(|| {
                    let mut sim = packed_box(law);
                    assert!(sim.particles.len() > 3 * CHUNK);
                    let mut cross = 0;
                    for _ in 0..150 {
                        sim.step().unwrap();
                        cross += sim.outbox.iter().map(|o| o.cross.len()).sum::<usize>();
                    }
                    (bits(&sim), cross, sim.rebuild_count())
                })
            };
            let (one, cross, rebuilds) = run(1);
            assert!(cross > 1000, "contacts across chunk borders must occur ({cross})");
            assert!(rebuilds > 1, "the window must include a neighbour rebuild");
            assert!(one == run(2).0, "2 threads differ from 1");
            assert!(one == run(3).0, "3 threads differ from 1");
        }
    }

    /// A polydisperse periodic gas drifting as a whole (1.5 m/s along x) with random
    /// velocities on top; optionally a resting prescribed group (like the chute's frozen base).
    fn drifting_gas(with_fixed: bool) -> Simulation {
        use crate::insertion::{SizeClass, random_packing};
        let domain = Domain { lo: [0.0; 3], hi: [0.3, 0.25, 0.25], periodic: [true; 3] };
        let classes = [SizeClass { diameter: 0.02, count: 300 }, SizeClass { diameter: 0.035, count: 80 }];
        let placed = random_packing(&domain, [0.0; 3], domain.hi, &classes, 0.0, 5, 1_000_000).unwrap();
        let mut material = Material::thesis_table_3_1();
        material.youngs_modulus = 1e7;
        let mut sim = Simulation::new(SimConfig::new(domain, material, 0.025)).unwrap();
        let fixed = sim.add_group("fixed", crate::group::Motion::Prescribed, [0.0; 3]);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(8);
        for (k, q) in placed.iter().enumerate() {
            let mut s = ParticleSpec::new(q.position, q.radius);
            if with_fixed && k % 8 == 0 {
                s.group = fixed;
            } else {
                s.velocity =
                    [0, 1, 2].map(|c| if c == 0 { 1.5 } else { 0.0 } + 0.4 * (rng.random::<f64>() - 0.5));
            }
            sim.add_particle(s).unwrap();
        }
        sim.set_time_step_from_safety_factor(0.25).unwrap();
        sim
    }

    /// Every touching pair, by brute force over the minimum image: (lower id, higher id).
    fn touching(sim: &Simulation) -> Vec<(u32, u32)> {
        let p = &sim.particles;
        let mut v = Vec::new();
        for a in 0..p.len() {
            for b in a + 1..p.len() {
                if !sim.is_free(a) && !sim.is_free(b) {
                    continue;
                }
                let d = sim.config().domain.minimum_image(sub(p.position[b], p.position[a]));
                if norm2(d) < (p.radius[a] + p.radius[b]).powi(2) {
                    v.push((p.id[a].min(p.id[b]), p.id[a].max(p.id[b])));
                }
            }
        }
        v.sort();
        v
    }

    /// The rebuild rule (two largest displacements, or the box bounding all displacements,
    /// within the skin) never lets a touching pair be missing from the list, and the box bound
    /// keeps a drifting packing's list longer than the half-skin rule would.
    #[test]
    fn rebuild_rule_never_misses_a_contact() {
        for with_fixed in [false, true] {
            let mut sim = drifting_gas(with_fixed);
            let mut checked = 0;
            for _ in 0..1500 {
                sim.step().unwrap();
                let mut listed: Vec<(u32, u32)> =
                    sim.contacts().map(|c| (c.id_a.min(c.id_b), c.id_a.max(c.id_b))).collect();
                listed.sort();
                let want = touching(&sim);
                checked += want.len();
                assert_eq!(listed, want, "step {}", sim.step_count());
            }
            assert!(checked > 5000, "the run must have many contacts ({checked})");
            // 1500 steps of drift at ≥ 1.5 m/s move every sphere by many skins.
            let travel = 1.5 * 1500.0 * sim.time_step();
            let half_skin_rebuilds = travel / (0.5 * sim.config().skin);
            if !with_fixed {
                assert!(
                    (sim.rebuild_count() as f64) < 0.5 * half_skin_rebuilds,
                    "{} rebuilds",
                    sim.rebuild_count()
                );
            }
        }
    }
}
