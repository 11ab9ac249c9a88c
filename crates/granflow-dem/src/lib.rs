//! Discrete element engine: polydisperse spheres (rigid clumps next) with Hertz-Mindlin and
//! linear contacts, periodic boxes, plane walls and prescribed-motion groups — the engine under
//! the numerical experiments of `granflow-cells` (thesis Ch. 3). It knows nothing of
//! experiments or constitutive models.
//!
//! # Module map
//! | module | job |
//! |---|---|
//! | [`material`] | species parameters and their mixing (thesis Eq. 3.2b) |
//! | [`contact`] | contact laws: Hertz-Mindlin PFC form (Eq. 3.1–3.3), calibrated damping, LAMMPS Hooke |
//! | [`particles`] | structure-of-arrays sphere columns |
//! | [`domain`], [`wall`], [`group`] | box and periodicity, plane walls, motion groups (prescribed translation and rotation, recorded force and torque) |
//! | [`neighbor`] | cell lists, Verlet skin, half pair list, fixed-order CSR |
//! | [`sim`] | [`Simulation`]: time stepping, force pass, records, contact iteration (its files: see the module) |
//! | [`config`] | the TOML config of a DEM box (`granflow dem run`) and the simulation it builds |
//! | [`checkpoint`] | bit-exact save/restore |
//! | [`insertion`] | random non-overlapping polydisperse packing |
//! | [`problems`] | benchmark set-ups (LAMMPS chute, plane-shear-like box), App. A.1 size classes |
//! | [`io`] | LAMMPS data files in; LAMMPS dumps, VTK, contact dumps out |
//!
//! # Quick start
//! ```
//! use granflow_dem::{Domain, Material, ParticleSpec, SimConfig, Simulation};
//! let domain = Domain { lo: [0.0; 3], hi: [0.2, 0.2, 0.2], periodic: [true; 3] };
//! let mut sim = Simulation::new(SimConfig::new(domain, Material::thesis_table_3_1(), 0.04)).unwrap();
//! let mut a = ParticleSpec::new([0.05, 0.1, 0.1], 0.02);
//! a.velocity = [1.0, 0.0, 0.0];
//! sim.add_particle(a).unwrap();
//! sim.add_particle(ParticleSpec::new([0.1, 0.1, 0.1], 0.02)).unwrap();
//! sim.set_time_step_from_safety_factor(0.25).unwrap();
//! sim.run(100).unwrap();
//! assert!(sim.thermo().kinetic_energy > 0.0);
//! ```

pub mod checkpoint;
pub mod clump;
pub mod config;
pub mod contact;
pub mod domain;
pub mod error;
pub mod group;
pub mod insertion;
pub mod io;
mod lanes;
pub mod material;
pub mod neighbor;
pub mod particles;
pub mod passes;
pub mod problems;
pub mod quat;
pub mod sim;
pub mod vec3;
pub mod wall;

pub use contact::{ContactModel, HertzDamping, HookeParams, WallMaterial};
pub use domain::Domain;
pub use error::DemError;
pub use group::{GroupId, Load, Motion};
pub use material::{Material, Mixing};
pub use particles::{ParticleSpec, Particles};
pub use sim::{
    Bodies, ClumpSpec, ContactView, FORCE_CHUNK, HEALTH_CHECK_INTERVAL, MAX_OVERLAP_FRACTION, SimConfig,
    Simulation, Thermo, WallContactView,
};
pub use wall::{CylinderSide, CylinderWall, PlaneWall, Wall};
