//! The plane-shear cell of thesis Sec. 3.2 (Fig. 3.1, App. A.1 and A.3): a periodic box of
//! polydisperse spheres sheared between two rough layers, to a measured steady state.
//!
//! # Cell (Sec. 3.2.1–3.2.2, App. A.1)
//! - Box `cells_x` d × `cells_y` d (default 9d × 9d), periodic in x and y; z open.
//! - Rough boundaries: square `cells_x` × `cells_y` arrays of spheres of diameter d, touching
//!   (spacing d), centres at z = d/2 (bottom) and z = (`height` − ½) d (top; App. A.1 `nz_` =
//!   10). The bottom layer moves in x at the prescribed velocity; the top layer moves only in z
//!   (servo, [`crate::servo`]) or is held (volume control).
//! - Flowing spheres: the seven radius classes of App. A.1 (0.008125 … 0.01104 m at half size,
//!   then `ini rad mult 2`; docs/thesis-conventions.md, "Radius classes of App. A.1"), scaled by d / 0.04 m (App. A.1's `d_` = 0.04 m), so
//!   their count-mean diameter is 0.974 d and the largest is d_max = 1.104 d, exactly as the
//!   listing ran; counts scaled to `particles` (default 750) by largest remainders.
//! - Material of Table 3.1 by default (ρ 1095 kg/m³, E 3.25 GPa, ν 0.34, ε 0.75, μs 0.6),
//!   Hertz-Mindlin with the PFC damping of Eq. 3.3 (calibrated damping selectable), no gravity.
//!
//! # Procedure (Sec. 3.2.2, App. A.1)
//! 1. *Generation*: random non-overlapping placement at half size in d < z < (`height` − 1) d
//!    (App. A.1 `gen … z d_ z_d`), then growth to full size in `growth_stages` stages of
//!    `growth_steps` steps, the free spheres' velocities being removed after each stage
//!    (stands in for PFC3D's default local damping during App. A.1's `ini rad mult 2; cycle
//!    4000`; the defaults 20 × 200 = 4000 steps match that cycle count).
//! 2. *Consolidation* for `consolidation_steps` steps (App. A.1: 5000) under σz by the servo.
//!    App. A.1 consolidates without viscous damping and switches it on for shearing; the engine's
//!    contact law is fixed for a run, so here consolidation runs with the shearing law. This
//!    only changes how the packing settles, not the sheared steady state that is measured.
//! 3. *Shearing*: the bottom layer's x-velocity is raised to `bottom_velocity` in `increments`
//!    equal steps held `increment_steps` steps each (App. A.1: 3 increments of 15 × 500 cycles),
//!    then held. Time is counted from the start of shearing (App. A.1 `set time 0.0`).
//! 4. *Steady state* ([`crate::steady`]): every so often once the full velocity has acted for
//!    `min_shear_time` (thesis: ≥ 4 s), the records are searched for the earliest start from
//!    which the cell void ratio, σz, τxz, the shear rate and the mean flow velocity show no
//!    drift beyond their noise over a window of at least `min_average_time` (the mean flow
//!    velocity catches the slow spreading of the shear from the driven wall, during which the
//!    other four can already look steady); the run ends when one is found (or at
//!    `max_shear_time` (default 4 × `min_shear_time`), with `steady_state_found = false` and the
//!    second half averaged).
//!
//! # Measurements (Sec. 3.2.3, App. A.1, A.3)
//! Every `sample_every` steps (thesis: 10) a sample is taken; `record_samples` samples make a
//! record (one row of the time series, the unit of the statistics). Signs: s = sign of the
//! bottom velocity; shear quantities are reported positive for the sense of the shear.
//! - Measurement region: the slab from `region_margin` · d_max above the top of the bottom layer
//!   (z = d) to `region_margin` · d_max below the bottom of the top layer, across the whole box
//!   (it replaces PFC3D's measurement sphere, which spans the same heights but a smaller
//!   volume). Stress tensor = contact part + kinetic part (Eq. 3.5), [`crate::measure`];
//!   `sigma_z` = σ_zz, `tau_xz` = s σ_xz; void ratio of the region from its solid fraction.
//! - Wall stresses: σz of the top layer (its load from the flowing spheres / A_h), of the bottom
//!   layer, and of the servo wall; τxz of the bottom layer (−s F_x/A_h).
//! - `void_ratio_cell`: App. A.1 `Void_R` = (A_h (H − d) − V_s)/V_s, H the height of the top of
//!   the top layer (where App. A.1's servo wall sits), V_s the volume of the flowing spheres plus
//!   one boundary layer.
//! - Layer profiles (Eq. 3.6a–h, 3.11; App. A.3): layers d_max thick from z = d, counted when
//!   the full velocity is reached; the central layers exclude `exclude_layers` at each end. The
//!   shear rate γ̇ = −s × slope of a least-squares line through the central layers' ⟨ū_xL⟩;
//!   granular temperature T = (⟨u′²_x⟩ + ⟨u²_y⟩ + ⟨u²_z⟩)/3 over the central layers (Eq. 3.6e–g).
//! - Coordination number and sliding fraction at the spheres with centres in the region.
//! - μ = τxz/σz, shear velocity γ̇d (d the nominal diameter, as the thesis's tables), inertial
//!   number I = γ̇d √(ρ/σz) and inverse Savage number Sa⁻¹ = σz/(ρ (γ̇d)²) (Eq. 3.8) by
//!   `granflow_rheology::{inertial_number, inverse_savage_number}`.
//!
//! # Statistics
//! Every summary value is the thesis's estimator over the steady window (plain means of the
//! records; layer quantities from the window's summed layer sums); its `_err` is the
//! Flyvbjerg–Petersen standard error of the same estimator evaluated record by record (derived
//! ratios μ, I, Sa⁻¹ linearised record by record, which keeps the correlation of their inputs).
//!
//! # Files
//! | file | job |
//! |---|---|
//! | `mod.rs` | [`PlaneShearCell`], [`Phase`], [`Observables`], [`Record`], checkpoints |
//! | `config.rs` | [`PlaneShearConfig`] and its sections, validation, the App. A.1 size classes |
//! | `setup.rs` | boundary layers, generation at half size, growth |
//! | `control.rs` | the phase sequence, servo or volume control, ramp, steady-state check |
//! | `record.rs` | samples and records |
//! | `summary.rs` | [`Summary`]: steady-state estimators and their standard errors |

mod config;
mod control;
mod record;
mod setup;
mod summary;

pub use crate::driver::{Phase, Progress};
pub use config::*;
use record::*;
use setup::*;
pub use summary::{SUMMARY_KEYS, Summary};

use serde::{Deserialize, Serialize};

use crate::measure::{LayerSums, Layers};
use crate::servo::StressServo;
use granflow_dem::error::DemError;
use granflow_dem::group::GroupId;
use granflow_dem::sim::Simulation;

macro_rules! observables {
    ($( $(#[$doc:meta])* $name:ident ),* $(,)?) => {
        /// Scalar observables of one record (means over its samples); SI units.
        #[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
        pub struct Observables {
            $( $(#[$doc])* pub $name: f64, )*
        }

        impl Observables {
            /// Field names, in order (CSV header).
            pub const NAMES: &'static [&'static str] = &[$(stringify!($name)),*];

            /// Field values in the order of [`Observables::NAMES`].
            pub fn values(&self) -> Vec<f64> {
                vec![$(self.$name),*]
            }

            fn add_scaled(&mut self, o: &Self, w: f64) {
                $( self.$name += w * o.$name; )*
            }
        }
    };
}

observables! {
    /// Height H of the top of the top layer, m.
    top_height,
    /// Cell void ratio (App. A.1 `Void_R`).
    void_ratio_cell,
    /// Solid fraction of the measurement region.
    solid_fraction,
    /// Void ratio of the measurement region.
    void_ratio,
    /// Void ratio of App. A.1's measurement sphere (centre at H/2, radius min(H/2 − d, L/2)),
    /// as PFC3D's `measure` porosity that the thesis's tables report.
    void_ratio_sphere,
    /// σ_xx of the region (contact + kinetic), Pa.
    sigma_xx,
    /// σ_yy of the region, Pa.
    sigma_yy,
    /// σ_zz of the region (contact + kinetic), Pa.
    sigma_z,
    /// Contact part of σ_zz, Pa.
    sigma_z_contact,
    /// Kinetic part of σ_zz (Eq. 3.5), Pa.
    sigma_z_kinetic,
    /// τ_xz = s σ_xz of the region, Pa.
    tau_xz,
    /// σz on the top layer from the flowing spheres, Pa.
    sigma_z_wall,
    /// σz on the bottom layer, Pa.
    sigma_z_bottom,
    /// σz the servo wall measured, Pa.
    sigma_z_servo,
    /// τxz on the bottom layer, −s F_x/A_h, Pa.
    tau_xz_wall,
    /// τxz on the top layer, s F_x/A_h, Pa.
    tau_xz_top,
    /// Shear rate from the region's mass-weighted velocity fit (−s dū_x/dz), 1/s.
    shear_rate_region,
    /// Coordination number in the region.
    coordination_number,
    /// Sliding fraction in the region.
    sliding_fraction,
    /// Translational kinetic energy of the flowing spheres, J.
    kinetic_energy,
    /// Mass-weighted mean x-velocity of all flowing spheres, s ū_x, m/s (its drift is the
    /// x-momentum still building up: (τ_bottom − τ_top) A_h = M dū/dt).
    flow_velocity,
    /// z-velocity of the top layer, m/s.
    top_velocity,
}

/// One record: `record_samples` samples averaged.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// Engine time of the record's last sample, s.
    pub time: f64,
    /// Time since the start of shearing (negative before), s.
    pub shear_time: f64,
    /// Phase in which it was taken.
    pub phase: Phase,
    /// Bottom-layer x-velocity, m/s.
    pub bottom_velocity: f64,
    /// The observables.
    pub obs: Observables,
    /// Layer sums of the record (shearing phase only; empty otherwise).
    pub layers: Vec<LayerSums>,
}

/// Everything besides the engine that a checkpoint must restore.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct CellState {
    config: PlaneShearConfig,
    geometry: Geometry,
    bottom: GroupId,
    top: GroupId,
    phase: Phase,
    phase_steps: u64,
    flow_ids: Vec<u32>,
    full_radius: Vec<f64>,
    servo: StressServo,
    volume_start: f64,
    volume_target: Option<f64>,
    shear_start_time: f64,
    /// Bottom velocity the ramp starts from (0 from rest; a stepped series starts from the
    /// previous point's velocity), m/s.
    ramp_from: f64,
    layers: Option<Layers>,
    records: Vec<Record>,
    first_shear_record: usize,
    acc: Accumulator,
    steady_start: Option<usize>,
    steady_found: bool,
    last_check: usize,
}

/// The plane-shear experiment: engine plus controllers and measurements.
#[derive(Clone, Debug)]
pub struct PlaneShearCell {
    /// The engine (read freely; stepping goes through [`PlaneShearCell::advance`]).
    pub sim: Simulation,
    state: CellState,
}

impl PlaneShearCell {
    /// The config the cell was built from.
    pub fn config(&self) -> &PlaneShearConfig {
        &self.state.config
    }

    /// Current phase.
    pub fn phase(&self) -> Phase {
        self.state.phase
    }

    /// True when the steady state has been measured (or the longest time reached).
    pub fn is_finished(&self) -> bool {
        self.state.phase == Phase::Done
    }

    /// All records so far (every phase after growth).
    pub fn records(&self) -> &[Record] {
        &self.state.records
    }

    /// The layers of the profile (known once the full velocity is reached).
    pub fn layers(&self) -> Option<&Layers> {
        self.state.layers.as_ref()
    }

    /// Largest flowing diameter d_max, m.
    pub fn max_diameter(&self) -> f64 {
        self.state.geometry.dmax
    }

    /// The critical time step of the grown packing, s (every flowing sphere at its full size,
    /// as `procedure.time_step` is checked against it; [`Simulation::critical_time_step`]).
    pub fn full_size_critical_time_step(&self) -> f64 {
        let mut grown = self.sim.clone();
        for (&id, &rf) in self.state.flow_ids.iter().zip(&self.state.full_radius) {
            if let Some(k) = grown.index_of(id) {
                // A full radius was accepted when the sphere was added, so this cannot fail.
                let _ = grown.set_radius(k, rf);
            }
        }
        grown.critical_time_step()
    }

    /// Steps of one record.
    pub fn record_steps(&self) -> u64 {
        self.state.config.measure.sample_every * self.state.config.measure.record_samples
    }

    /// Serialises the engine, the controllers and every record (restorable bit for bit), with
    /// an opaque caller blob.
    pub fn to_checkpoint(&self, extra: &[u8]) -> Result<Vec<u8>, DemError> {
        crate::driver::cell_to_checkpoint(&self.sim, &self.state, extra)
    }

    /// Restores a cell (and the caller blob) from [`PlaneShearCell::to_checkpoint`] bytes.
    pub fn from_checkpoint(bytes: &[u8]) -> Result<(Self, Vec<u8>), DemError> {
        let (sim, state, extra) = crate::driver::cell_from_checkpoint::<CellState>(bytes, "plane-shear")?;
        Ok((Self { sim, state }, extra))
    }
}

crate::driver::experiment_by_inherent_methods!(PlaneShearCell, Summary);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn size_classes_follow_app_a1() {
        let c = PlaneShearConfig::new(0.04, 1000.0, 1.0);
        let k = c.size_classes();
        // App. A.1: generation radius 0.008125 m, doubled: diameter 0.0325 m, 25 spheres;
        // 0.01104 m: diameter 0.04416 m, 100 spheres.
        assert!((k[0].diameter - 0.0325).abs() < 1e-15, "{}", k[0].diameter);
        assert_eq!(k[0].count, 25);
        assert!((k[6].diameter - 0.04416).abs() < 1e-15);
        assert_eq!(k[6].count, 100);
        assert_eq!(k.iter().map(|c| c.count).sum::<usize>(), 750);
        let mut c2 = c.clone();
        c2.cell.particles = 200;
        let k2 = c2.size_classes();
        assert_eq!(k2.iter().map(|c| c.count).sum::<usize>(), 200);
        assert!((DMAX_OVER_D - 1.104).abs() < 1e-12);
    }

    #[test]
    fn validation_names_fields() {
        let mut c = PlaneShearConfig::new(0.04, 1000.0, 1.0);
        c.shear.bottom_velocity = 0.0;
        assert!(c.validate().unwrap_err().to_string().contains("shear.bottom_velocity"));
        let mut c = PlaneShearConfig::new(0.04, -1.0, 1.0);
        assert!(c.validate().unwrap_err().to_string().contains("control.sigma_z"));
        c.control.sigma_z = 1.0;
        c.cell.particles = 3000;
        assert!(PlaneShearCell::new(c).unwrap_err().to_string().contains("cell.particles"));
    }
}
