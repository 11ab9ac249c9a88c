//! The saved state of a simulation (what a checkpoint holds) and its restoration.

use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

use crate::contact::ContactModel;
use crate::domain::Domain;
use crate::error::DemError;
use crate::group::{Group, Load};
use crate::material::Material;
use crate::particles::Particles;
use crate::vec3::Vec3;
use crate::wall::Wall;

use super::*;

/// [`SimConfig`] in a non-self-describing-friendly shape (postcard cannot read internally
/// tagged enums such as [`ContactModel`]).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct SavedConfig {
    pub(crate) domain: Domain,
    pub(crate) species: Vec<Material>,
    pub(crate) hertz: Option<(crate::contact::HertzDamping, crate::material::Mixing)>,
    pub(crate) hooke: Option<crate::contact::HookeParams>,
    pub(crate) gravity: Vec3,
    pub(crate) skin: f64,
    pub(crate) sort_interval: u32,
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
    pub(crate) fn into_config(self) -> Result<SimConfig, DemError> {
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
    pub bodies: Bodies,
    pub walls: Vec<Wall>,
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
    pub pair_slots: Vec<ContactSlot>,
    pub wall_keys: Vec<u64>,
    pub wall_slots: Vec<ContactSlot>,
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
            bodies: self.bodies.clone(),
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
        sim.bodies = s.bodies;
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
            let cur_walls: Vec<Vec3> = sim.walls.iter().map(|w| w.reference_point()).collect();
            for (w, r) in sim.walls.iter_mut().zip(&s.wall_ref_points) {
                w.set_reference_point(*r);
            }
            sim.build_lists(&s.ref_positions);
            for (w, c) in sim.walls.iter_mut().zip(cur_walls) {
                w.set_reference_point(c);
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
