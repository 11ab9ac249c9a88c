//! The ring shear cell of thesis Sec. 3.3 (Fig. 3.5, App. A.4; Tables 3.3, 3.4) and the
//! cylindrical shear cell of Sec. 5.3.1 (Fig. 5.9): spheres in an annulus between two
//! frictionless vertical cylinders, sheared between two rough plates, to a measured steady state.
//!
//! # Cell (Sec. 3.3.1, App. A.4)
//! - Annulus R_i ≤ r ≤ R_o about the z axis, bounded by two frictionless cylindrical walls
//!   (`wall id 1, 2 … fric 0.0`); `cell.inner_radius = 0` is the cylindrical shear cell of
//!   Sec. 5.3.1 (no inner wall). No gravity (Sec. 3.3.1).
//! - Rough plates (App. A.4 `rough_topsurface`, `rough_bottomsurface`): concentric rings of
//!   spheres of diameter d, ring m at radius r_m = R_o − d/2 − (m − 1) d, m = 1 … ⌊(R_o − R_i)/d⌋
//!   (`nr_`), each with ⌊2π / (2 atan(r / √(r_m² − r²)))⌋ spheres (r = d/2: neighbours on a ring
//!   touch) at angles 2π(n − 1)/num; a ring whose radius is below r (only in the cylindrical
//!   cell) is one sphere on the axis. Bottom plate centres at z = d/2, top plate at
//!   z = H − d/2 (`zz = H_ − r_`).
//! - The bottom plate rotates about z at ω_z, reached in `shear.increments` equal increments
//!   held `shear.increment_steps` steps each (App. A.4: 4 × `cyc 5000`). The top plate moves
//!   only along z under the servo of Eq. 3.7 ([`crate::servo::PlateServo`], f_s =
//!   `control.servo_coefficient`, App. A.4 `_alpha` = 4.25) and is held against rotation
//!   (`clump fix xspin yspin zspin x y`); its torque about z is recorded.
//! - Flowing spheres ([`generate_flowing_spheres`]): the size distribution of Fig. 3.3 as App.
//!   A.4 lists it (diameters 0.8125 d … 1.104 d; [`RingShearConfig::size_classes`]), placed
//!   at random without overlap at half size in the annulus between the plates (App. A.4
//!   `gen … z d_ H_d` with `Filtering_balls`), then grown to full size.
//!
//! # Procedure (Sec. 3.3.2, App. A.4)
//! 1. *Generation and growth*: random placement at half size, growth in
//!    `procedure.growth_stages` stages of `procedure.growth_steps` (20 × 200 = App. A.4's
//!    `ini rad mult 2; Cycle 4000`), the velocities removed after each stage, the top plate
//!    held at its initial height.
//! 2. *Consolidation* for `procedure.consolidation_steps` under σz by the servo (A.4 solves to an
//!    unbalanced-force ratio of 0.045 instead; as in the plane-shear cell, the shearing
//!    contact law acts throughout).
//! 3. *Ramp* of ω_z (time is counted from its start, App. A.4 `set time 0.0`), then
//!    *shearing* at ω_z for at least `shear.min_shear_time` (Sec. 3.3.2: 2.0 s).
//! 4. *Steady state* ([`crate::steady`]), the plane-shear cell's test: the earliest start from
//!    which the void ratio, σz, τ (top and bottom plate) and the mean angular velocity of the
//!    flowing spheres show no drift beyond their noise over at least `shear.min_average_time`;
//!    the run ends there, or at `shear.max_shear_time` with `steady_state_found = false` and the
//!    second half averaged.
//!
//! # Measurements (Sec. 3.3.3)
//! Every `measure.sample_every` steps a sample, `measure.record_samples` samples a record.
//! s = sign ω_z; torques and velocities are reported positive for the sense of the shear.
//! - Heights: H_s from the bottom of the bottom plate to the top of the top plate (z_top + d/2);
//!   H_d = H_s − d, the distance between the plates' sphere centres (Sec. 3.3.3).
//! - `void_ratio` e = A_h H_d / V_s − 1, A_h = π(R_o² − R_i²), V_s the volume of the flowing
//!   spheres **plus one plate's spheres** (the half of each plate's spheres that lies between
//!   the centre planes). This is the solid volume the thesis divides by: with the 13,330
//!   spheres of Sec. 3.3.2 (App. A.4's distribution, V = 8.233·10⁻⁴ m³) and the 1504 spheres of
//!   an 8-ring plate (9.844·10⁻⁵ m³), Table 3.3 case 12 (R_o = 0.17 m, R_i = 0.13 m, H_s =
//!   5.01 cm) gives e = 0.8445 against the printed 0.845; the flowing spheres alone give 1.065,
//!   with both plates whole 0.667. Cases 10–13 also give the same V_s/A_h = H_d/(1 + e) to
//!   0.05 %, which holds only with the particle count proportional to the thickness (6665 at
//!   4 d = App. A.4, 13,330 at 8 d = Sec. 3.3.2); docs/ring-shear.md.
//! - `sigma_z`: σ_Z^m = F_SC/A_h on the top plate (what the servo reads; Eq. 3.7);
//!   `sigma_z_bottom` on the bottom plate; `sigma_z_region`: σ_zz (contact + kinetic,
//!   Eq. 3.5) of the region d_max away from both plates ([`crate::measure::measure_slab`] over
//!   the annulus area).
//! - `tau_xz`: τ = 3 T_z / (2π (R_o³ − R_i³)) (Eq. 3.9) with T_z the torque about z on the top
//!   plate; `tau_xz_bottom` the same from the bottom plate's torque (a check: with frictionless
//!   cylinders the two agree in a steady state).
//! - `shear_rate`: γ̇ = ω_z R / H_d (Eq. 3.10), R = (R_o + R_i)/2. `shear_rate_profile`: R times
//!   the slope −s dΩ/dz of the mean angular velocity Ω(z) of the central layers (each layer's
//!   least-squares Ω = Σ m u_θ r / Σ m r²), the plane-shear cell's estimator in the rotating
//!   frame.
//! - `inverse_savage` Sa⁻¹ = σz / (ρ d² γ̇²) (Eq. 3.8), `shear_velocity` γ̇d and I with the
//!   nominal d (the thesis's tables), μ = τ/σz.
//! - Profiles over an r × z grid: `measure.radial_bins` bins across [R_i, R_o] (a sphere
//!   counts in the bin of its centre) and layers d_max thick from z = d (the plane-shear cell's
//!   layers; z portions exact, Eq. 3.11). Per bin: solid fraction, mean azimuthal velocity
//!   ū_θ, angular velocity Ω, granular temperature T = (⟨(u_θ − Ω r)²⟩ + ⟨u_r²⟩ + ⟨u_z²⟩)/3
//!   (Eq. 3.6e–g in cylindrical components), coordination number and sliding fraction at the
//!   spheres whose centres are in the bin. The vertical profile sums the grid over r, the radial
//!   profile over the central layers; the radial profile also gives the local shear rate
//!   γ̇(r) = −s r dΩ/dz and ω_z r / H_d — the cylindrical cell's shear rate varies with r.
//!   `granular_temperature`, `coordination_number` and `sliding_fraction` of the summary are
//!   those of the central layers.
//!
//! # Statistics
//! As the plane-shear cell: window means of the records, Flyvbjerg–Petersen standard errors,
//! ratios linearised record by record. Profiles over the window from the grid summed in blocks
//! of [`GRID_BLOCK_RECORDS`] records (the first block that starts inside the window onwards).
//!
//! # Clumps
//! The flowing particles are made by one function, [`generate_flowing_spheres`], which returns
//! (centre, radius) pairs; the thesis's angular particles (App. A.4 `frac_cl`, a three-sphere
//! clump of the same volume) will replace a fraction of them there.
//!
//! # Files
//! | file | job |
//! |---|---|
//! | `mod.rs` | [`RingShearCell`], [`Observables`], [`Record`], checkpoints |
//! | `config.rs` | [`RingShearConfig`] and its sections, validation |
//! | `setup.rs` | plates, walls, generation, growth |
//! | `control.rs` | the phase sequence, servo, ramp, steady-state check |
//! | `record.rs` | samples, records, the r × z grid |
//! | `summary.rs` | [`Summary`], profiles |

mod config;
mod control;
mod record;
mod setup;
mod summary;

pub use crate::driver::{Phase, Progress};
pub use config::*;
pub use record::RingBin;
use record::*;
use setup::*;
pub use setup::{FlowingSphere, generate_flowing_spheres, plate_ring_positions};
pub use summary::{RadialProfile, SUMMARY_KEYS, Summary, VerticalProfile, torque_to_shear_stress};

use serde::{Deserialize, Serialize};

use crate::servo::PlateServo;
use granflow_dem::error::DemError;
use granflow_dem::group::GroupId;
use granflow_dem::sim::Simulation;

/// Records per block of the summed r × z grid.
pub const GRID_BLOCK_RECORDS: usize = 32;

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
    /// Sample height H_s (bottom of the bottom plate to the top of the top plate), m.
    height,
    /// Effective height H_d = H_s − d (plate centre to plate centre), m.
    effective_height,
    /// Void ratio e = A_h H_d / V_s − 1 (module documentation).
    void_ratio,
    /// σ_Z^m on the top plate, F_SC/A_h (Eq. 3.7), Pa.
    sigma_z,
    /// σz on the bottom plate, Pa.
    sigma_z_bottom,
    /// σ_zz of the region (contact + kinetic, Eq. 3.5), Pa.
    sigma_z_region,
    /// Solid fraction of the region.
    solid_fraction_region,
    /// s T_z on the top plate, N m.
    torque_top,
    /// −s T_z on the bottom plate, N m.
    torque_bottom,
    /// τ from the top plate's torque (Eq. 3.9), Pa.
    tau_xz,
    /// τ from the bottom plate's torque (Eq. 3.9), Pa.
    tau_xz_bottom,
    /// γ̇ = ω R / H_d (Eq. 3.10) with the bottom plate's current ω, 1/s.
    shear_rate,
    /// s L_z / Σ m r² of the flowing spheres, rad/s.
    flow_angular_velocity,
    /// Translational kinetic energy of the flowing spheres, J.
    kinetic_energy,
    /// z-velocity of the top plate (Eq. 3.7), m/s.
    plate_velocity,
    /// Coordination number in the region.
    coordination_number,
    /// Sliding fraction in the region.
    sliding_fraction,
}

/// One record: `measure.record_samples` samples averaged.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// Engine time of the record's last sample, s.
    pub time: f64,
    /// Time since the start of the ramp (negative before), s.
    pub shear_time: f64,
    /// Phase in which it was taken.
    pub phase: Phase,
    /// Bottom plate's angular velocity, rad/s.
    pub angular_velocity: f64,
    /// The observables.
    pub obs: Observables,
    /// Vertical layer sums of the record (summed over r; shearing phase only, else empty).
    pub layers: Vec<RingBin>,
}

/// The r × z grid summed over [`GRID_BLOCK_RECORDS`] shearing records.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GridBlock {
    /// Index of the first record (among the shearing records) in the block.
    pub first_record: usize,
    /// Records summed so far.
    pub records: usize,
    /// Bins, radial index fastest: `grid[layer * radial_bins + bin]`.
    pub grid: Vec<RingBin>,
}

/// Everything besides the engine that a checkpoint must restore.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct CellState {
    config: RingShearConfig,
    geometry: Geometry,
    bottom: GroupId,
    top: GroupId,
    phase: Phase,
    phase_steps: u64,
    flow_ids: Vec<u32>,
    full_radius: Vec<f64>,
    /// The flowing clumps by id (the engine's clump indices change at re-sorts) and their
    /// present size relative to the full one (the volume of the sphere each replaced).
    clumps: Vec<u32>,
    clump_size: f64,
    clump_start: f64,
    servo: PlateServo,
    shear_start_time: f64,
    grid: Option<Grid>,
    records: Vec<Record>,
    first_shear_record: usize,
    blocks: Vec<GridBlock>,
    acc: Accumulator,
    steady_start: Option<usize>,
    steady_found: bool,
    last_check: usize,
}

/// The ring-shear experiment: engine plus controllers and measurements.
#[derive(Clone, Debug)]
pub struct RingShearCell {
    /// The engine (read freely; stepping goes through [`RingShearCell::advance`]).
    pub sim: Simulation,
    state: CellState,
}

impl RingShearCell {
    /// The config the cell was built from.
    pub fn config(&self) -> &RingShearConfig {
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

    /// Spheres of one plate.
    pub fn plate_spheres(&self) -> usize {
        self.state.geometry.plate_spheres
    }

    /// V_s of the void ratio: flowing spheres plus one plate's spheres, m³.
    pub fn solids_volume(&self) -> f64 {
        self.state.geometry.solids_volume
    }

    /// Horizontal area A_h = π (R_o² − R_i²), m².
    pub fn area(&self) -> f64 {
        self.state.geometry.area
    }

    /// Largest flowing diameter d_max, m.
    pub fn max_diameter(&self) -> f64 {
        self.state.geometry.dmax
    }

    /// Steps of one record.
    pub fn record_steps(&self) -> u64 {
        self.state.config.measure.sample_every * self.state.config.measure.record_samples
    }

    /// The critical time step of the grown packing, s (every flowing sphere at full size).
    pub fn full_size_critical_time_step(&self) -> f64 {
        let mut grown = self.sim.clone();
        for (&id, &rf) in self.state.flow_ids.iter().zip(&self.state.full_radius) {
            if let Some(k) = grown.index_of(id) {
                // A full radius was accepted when the sphere was added, so this cannot fail.
                let _ = grown.set_radius(k, rf);
            }
        }
        for &id in &self.state.clumps {
            // Likewise a full-size clump.
            if let Some(b) = grown.clump_index(id) {
                let _ = grown.scale_clump(b, 1.0 / self.state.clump_size);
            }
        }
        grown.critical_time_step()
    }

    /// Serialises the engine, the controllers and every record (restorable bit for bit), with
    /// an opaque caller blob.
    pub fn to_checkpoint(&self, extra: &[u8]) -> Result<Vec<u8>, DemError> {
        crate::driver::cell_to_checkpoint(&self.sim, &self.state, extra)
    }

    /// Restores a cell (and the caller blob) from [`RingShearCell::to_checkpoint`] bytes.
    pub fn from_checkpoint(bytes: &[u8]) -> Result<(Self, Vec<u8>), DemError> {
        let (sim, state, extra) = crate::driver::cell_from_checkpoint::<CellState>(bytes, "ring-shear")?;
        Ok((Self { sim, state }, extra))
    }
}

crate::driver::experiment_by_inherent_methods!(RingShearCell, Summary);
