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
//!   then `ini rad mult 2`; READING.md #18), scaled by d / 0.04 m (App. A.1's `d_` = 0.04 m), so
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

use serde::{Deserialize, Serialize};

use granflow_rheology::kinetic::{solid_fraction, void_ratio};
use granflow_rheology::{inertial_number, inverse_savage_number};

use crate::measure::{
    LayerProfile, LayerSums, Layers, Slab, central_fluctuations, linear_fit, measure_slab,
    sphere_solid_fraction,
};
use crate::servo::{ServoParams, StressServo};
use crate::steady::{BlockStats, DriftTest, block_average, steady_start};
use granflow_dem::checkpoint;
use granflow_dem::contact::{ContactModel, HertzDamping};
use granflow_dem::domain::Domain;
use granflow_dem::error::{DemError, check_range};
use granflow_dem::group::{GroupId, Motion};
use granflow_dem::insertion::{SizeClass, random_packing};
use granflow_dem::material::{Material, Mixing, effective_moduli};
use granflow_dem::particles::ParticleSpec;
use granflow_dem::problems::app_a1_size_classes;
use granflow_dem::sim::{SimConfig, Simulation};

/// App. A.1's nominal particle diameter `d_` = 0.04 m, to which its radius classes belong.
pub const APP_A1_NOMINAL_DIAMETER: f64 = 0.04;
/// Count-mean diameter of App. A.1's classes as listed (2 × the radii, counts from the id
/// ranges): Σ 4 r_k c_k / 750 = 0.0389553… m.
pub const APP_A1_LISTING_MEAN_DIAMETER: f64 = 29.2165 / 750.0;
/// Flowing spheres of App. A.1.
pub const APP_A1_PARTICLES: usize = 750;

/// The cell's geometry and sphere set.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CellSection {
    /// Nominal particle diameter d, m, > 0: the boundary spheres' diameter, the box unit and
    /// the d of γ̇d, I and Sa⁻¹ (App. A.1 `d_`; thesis Table 3.2: 1 mm or 40 mm).
    pub diameter: f64,
    /// Box length in x in units of d and boundary spheres per row (default 9), ≥ 3.
    #[serde(default = "nine")]
    pub cells_x: usize,
    /// Box length in y in units of d (default 9), ≥ 3.
    #[serde(default = "nine")]
    pub cells_y: usize,
    /// Initial model height in units of d including both boundary layers (App. A.1 `nz_`,
    /// default 10), > 2 + 1.104 (room for one largest sphere).
    #[serde(default = "ten")]
    pub height: f64,
    /// Number of flowing spheres (default 750, App. A.1), ≥ 1.
    #[serde(default = "default_particles")]
    pub particles: usize,
    /// Seed of the random generation.
    #[serde(default = "one_u64")]
    pub seed: u64,
}

fn nine() -> usize {
    9
}
fn ten() -> f64 {
    10.0
}
fn default_particles() -> usize {
    APP_A1_PARTICLES
}
fn one_u64() -> u64 {
    1
}

/// Contact law options (Hertz-Mindlin, thesis Eq. 3.1–3.3).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactSection {
    /// `"pfc"` (Eq. 3.3, what the thesis ran; default), `"calibrated"` or `"none"`.
    #[serde(default)]
    pub damping: HertzDamping,
    /// `"pfc"` (Eq. 3.2b, default) or `"hertz"`.
    #[serde(default)]
    pub mixing: Mixing,
}

/// Stress or volume control of the top layer.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ControlMode {
    /// The servo holds σz on the top layer throughout (thesis Sec. 3.2).
    #[default]
    Stress,
    /// Consolidate under σz, then hold the gap fixed (Campbell 2002; thesis objective 2).
    Volume,
}

/// How the top boundary is controlled.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlSection {
    /// `"stress"` (default) or `"volume"`.
    #[serde(default)]
    pub mode: ControlMode,
    /// Applied vertical stress σz, Pa, > 0 (stress control; the consolidation stress for volume
    /// control).
    pub sigma_z: f64,
    /// Volume control: the cell void ratio (App. A.1 `Void_R`) to which the gap is moved during
    /// the velocity ramp, > 0; omitted: the consolidated gap is kept.
    #[serde(default)]
    pub void_ratio: Option<f64>,
    /// Servo gains (thesis Eq. 3.4).
    #[serde(default)]
    pub servo: ServoParams,
}

/// The shearing and how long it lasts.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShearSection {
    /// x-velocity of the bottom layer, m/s, finite and non-zero (App. A.1 `velo_`).
    pub bottom_velocity: f64,
    /// Equal velocity increments of the ramp (App. A.1 `incr_` = 3), ≥ 1.
    #[serde(default = "three")]
    pub increments: u32,
    /// Steps each increment is held (App. A.1: 15 × 500 = 7500), ≥ 1.
    #[serde(default = "default_increment_steps")]
    pub increment_steps: u64,
    /// Least time at the full velocity before the run may end, s, > 0 (thesis: 4 s).
    #[serde(default = "four")]
    pub min_shear_time: f64,
    /// Shortest steady window to average over, s, > 0 (default 2 s).
    #[serde(default = "two_f64")]
    pub min_average_time: f64,
    /// Longest time at the full velocity, s (default 4 × `min_shear_time`), ≥ `min_shear_time`.
    #[serde(default)]
    pub max_shear_time: Option<f64>,
}

fn three() -> u32 {
    3
}
fn default_increment_steps() -> u64 {
    7500
}
fn four() -> f64 {
    4.0
}
fn one_f64() -> f64 {
    1.0
}
fn two_f64() -> f64 {
    2.0
}

/// Set-up and time step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProcedureSection {
    /// Δt as a fraction of the Rayleigh step, in (0, 1] (App. A.1 `Safety_fac` 0.25).
    #[serde(default = "quarter")]
    pub safety_factor: f64,
    /// Or an explicit Δt, s (overrides `safety_factor`).
    #[serde(default)]
    pub time_step: Option<f64>,
    /// Growth stages from half to full size, ≥ 1 (default 20).
    #[serde(default = "twenty")]
    pub growth_stages: u32,
    /// Steps per growth stage, ≥ 1 (default 200).
    #[serde(default = "two_hundred")]
    pub growth_steps: u64,
    /// Consolidation steps under σz, ≥ 0 (App. A.1: 5000).
    #[serde(default = "five_thousand")]
    pub consolidation_steps: u64,
    /// Verlet skin in units of d, > 0 (default 0.1).
    #[serde(default = "tenth")]
    pub skin: f64,
}

fn quarter() -> f64 {
    0.25
}
fn twenty() -> u32 {
    20
}
fn two_hundred() -> u64 {
    200
}
fn five_thousand() -> u64 {
    5000
}
fn tenth() -> f64 {
    0.1
}

impl Default for ProcedureSection {
    fn default() -> Self {
        Self {
            safety_factor: 0.25,
            time_step: None,
            growth_stages: 20,
            growth_steps: 200,
            consolidation_steps: 5000,
            skin: 0.1,
        }
    }
}

/// Sampling, measurement region and steady-state test.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeasureSection {
    /// Steps between samples, ≥ 1 (thesis: 10).
    #[serde(default = "ten_u64")]
    pub sample_every: u64,
    /// Samples per record, ≥ 1 (default 16).
    #[serde(default = "sixteen")]
    pub record_samples: u64,
    /// Distance of the region from each boundary layer, in units of d_max, ≥ 0 (default 1).
    #[serde(default = "one_f64")]
    pub region_margin: f64,
    /// Layers left out at each end of the profile for γ̇ and T (default 1; Fig. 3.2: "one to
    /// two layers close to the boundaries are filtered out").
    #[serde(default = "one_usize")]
    pub exclude_layers: usize,
    /// Steady-state drift test.
    #[serde(default)]
    pub drift: DriftTest,
}

fn ten_u64() -> u64 {
    10
}
fn sixteen() -> u64 {
    16
}
fn one_usize() -> usize {
    1
}

impl Default for MeasureSection {
    fn default() -> Self {
        Self {
            sample_every: 10,
            record_samples: 16,
            region_margin: 1.0,
            exclude_layers: 1,
            drift: DriftTest::default(),
        }
    }
}

/// A plane-shear experiment (the TOML config of `granflow dem plane-shear`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlaneShearConfig {
    /// Geometry.
    pub cell: CellSection,
    /// Particle and boundary material (default thesis Table 3.1).
    #[serde(default = "Material::thesis_table_3_1")]
    pub material: Material,
    /// Contact law.
    #[serde(default)]
    pub contact: ContactSection,
    /// Top-boundary control.
    pub control: ControlSection,
    /// Shearing.
    pub shear: ShearSection,
    /// Set-up.
    #[serde(default)]
    pub procedure: ProcedureSection,
    /// Measurements.
    #[serde(default)]
    pub measure: MeasureSection,
}

impl PlaneShearConfig {
    /// A stress-controlled thesis cell (9d × 9d × 10d, 750 spheres, Table 3.1) at nominal
    /// diameter `diameter` (m), vertical stress `sigma_z` (Pa) and bottom velocity (m/s).
    pub fn new(diameter: f64, sigma_z: f64, bottom_velocity: f64) -> Self {
        Self {
            cell: CellSection {
                diameter,
                cells_x: 9,
                cells_y: 9,
                height: 10.0,
                particles: APP_A1_PARTICLES,
                seed: 1,
            },
            material: Material::thesis_table_3_1(),
            contact: ContactSection::default(),
            control: ControlSection {
                mode: ControlMode::Stress,
                sigma_z,
                void_ratio: None,
                servo: ServoParams::default(),
            },
            shear: ShearSection {
                bottom_velocity,
                increments: 3,
                increment_steps: 7500,
                min_shear_time: 4.0,
                min_average_time: 2.0,
                max_shear_time: None,
            },
            procedure: ProcedureSection::default(),
            measure: MeasureSection::default(),
        }
    }

    /// Checks every field against its range (errors name the field).
    pub fn validate(&self) -> Result<(), DemError> {
        let c = &self.cell;
        check_range("cell.diameter", c.diameter, 0.0, f64::INFINITY, true, true)?;
        if c.cells_x < 3 || c.cells_y < 3 {
            return Err(DemError::InvalidSetup(format!(
                "cell.cells_x = {}, cell.cells_y = {}: both must be at least 3",
                c.cells_x, c.cells_y
            )));
        }
        check_range("cell.height", c.height, 2.0 + DMAX_OVER_D, f64::INFINITY, true, true)?;
        if c.particles == 0 {
            return Err(DemError::InvalidSetup("cell.particles = 0: at least one flowing sphere".into()));
        }
        self.material.validate("material")?;
        check_range("control.sigma_z", self.control.sigma_z, 0.0, f64::INFINITY, true, true)?;
        if let Some(e) = self.control.void_ratio {
            check_range("control.void_ratio", e, 0.0, f64::INFINITY, true, true)?;
            if self.control.mode != ControlMode::Volume {
                return Err(DemError::InvalidSetup(
                    "control.void_ratio is only used with control.mode = \"volume\"".into(),
                ));
            }
        }
        self.control.servo.validate("control.servo")?;
        let s = &self.shear;
        if !s.bottom_velocity.is_finite() || s.bottom_velocity == 0.0 {
            return Err(DemError::OutOfRange {
                field: "shear.bottom_velocity".into(),
                value: s.bottom_velocity,
                expected: "a finite non-zero velocity (m/s)".into(),
            });
        }
        if s.increments == 0 || s.increment_steps == 0 {
            return Err(DemError::InvalidSetup(
                "shear.increments and shear.increment_steps must be ≥ 1".into(),
            ));
        }
        check_range("shear.min_shear_time", s.min_shear_time, 0.0, f64::INFINITY, true, true)?;
        check_range("shear.min_average_time", s.min_average_time, 0.0, f64::INFINITY, true, true)?;
        if let Some(m) = s.max_shear_time {
            check_range("shear.max_shear_time", m, s.min_shear_time, f64::INFINITY, false, true)?;
        }
        let p = &self.procedure;
        check_range("procedure.safety_factor", p.safety_factor, 0.0, 1.0, true, false)?;
        if let Some(dt) = p.time_step {
            check_range("procedure.time_step", dt, 0.0, f64::INFINITY, true, true)?;
        }
        if p.growth_stages == 0 || p.growth_steps == 0 {
            return Err(DemError::InvalidSetup(
                "procedure.growth_stages and procedure.growth_steps must be ≥ 1".into(),
            ));
        }
        check_range("procedure.skin", p.skin, 0.0, f64::INFINITY, true, true)?;
        let m = &self.measure;
        if m.sample_every == 0 || m.record_samples == 0 {
            return Err(DemError::InvalidSetup(
                "measure.sample_every and measure.record_samples must be ≥ 1".into(),
            ));
        }
        check_range("measure.region_margin", m.region_margin, 0.0, f64::INFINITY, false, true)?;
        check_range("measure.drift.z", m.drift.z, 0.0, f64::INFINITY, true, true)?;
        check_range(
            "measure.drift.relative_tolerance",
            m.drift.relative_tolerance,
            0.0,
            f64::INFINITY,
            false,
            true,
        )?;
        Ok(())
    }

    /// The flowing spheres' size classes: App. A.1's classes scaled by d / 0.04 m, counts scaled
    /// to `cell.particles` by largest remainders.
    pub fn size_classes(&self) -> Vec<SizeClass> {
        let classes =
            app_a1_size_classes(APP_A1_LISTING_MEAN_DIAMETER * self.cell.diameter / APP_A1_NOMINAL_DIAMETER);
        let n = self.cell.particles;
        if n == APP_A1_PARTICLES {
            return classes;
        }
        let exact: Vec<f64> =
            classes.iter().map(|c| c.count as f64 * n as f64 / APP_A1_PARTICLES as f64).collect();
        let mut counts: Vec<usize> = exact.iter().map(|x| x.floor() as usize).collect();
        let mut order: Vec<usize> = (0..classes.len()).collect();
        order.sort_by(|&a, &b| (exact[b] - exact[b].floor()).total_cmp(&(exact[a] - exact[a].floor())));
        let missing = n - counts.iter().sum::<usize>();
        for &k in order.iter().take(missing) {
            counts[k] += 1;
        }
        classes
            .iter()
            .zip(counts)
            .map(|(c, count)| SizeClass { diameter: c.diameter, count })
            .filter(|c| c.count > 0)
            .collect()
    }
}

/// Largest flowing diameter over d: 4 × 0.01104 m / 0.04 m (App. A.1's largest radius,
/// doubled by `ini rad mult 2`).
pub const DMAX_OVER_D: f64 = 0.04416 / 0.04;

/// Phase of the experiment.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Phase {
    /// Random generation at half size and growth (App. A.1 `ini rad mult 2`).
    Growth,
    /// Consolidation under σz.
    Consolidation,
    /// Bottom velocity raised in increments.
    Ramp,
    /// Full bottom velocity.
    Shearing,
    /// Steady state measured (or the longest shearing time reached).
    Done,
}

impl Phase {
    /// Name as in the config and the CSV.
    pub fn name(&self) -> &'static str {
        match self {
            Phase::Growth => "growth",
            Phase::Consolidation => "consolidation",
            Phase::Ramp => "ramp",
            Phase::Shearing => "shearing",
            Phase::Done => "done",
        }
    }
}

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

/// Geometry derived from the config.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
struct Geometry {
    d: f64,
    area: f64,
    dmax: f64,
    /// V_s of App. A.1 `Void_R`: flowing spheres + one boundary layer, m³.
    solids_volume: f64,
    sign: f64,
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
struct Accumulator {
    samples: u64,
    obs: Observables,
    layers: Vec<LayerSums>,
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

/// Where a run stands.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// Current phase.
    pub phase: Phase,
    /// Engine steps done.
    pub step: u64,
    /// Estimated total steps (grows if the steady state takes longer than the minimum).
    pub estimated_total_steps: u64,
    /// Time since the start of shearing (negative before), s.
    pub shear_time: f64,
}

/// The steady-state values every summary carries, each with an `_err` twin (issue 5: the keys
/// of `summary.json`).
pub const SUMMARY_KEYS: [&str; 11] = [
    "void_ratio",
    "sigma_z",
    "tau_xz",
    "mu",
    "shear_rate",
    "shear_velocity",
    "inertial_number",
    "inverse_savage",
    "granular_temperature",
    "coordination_number",
    "sliding_fraction",
];

/// Steady-state results (summary.json). Every value has an `_err` twin: its standard error.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Void ratio of the measurement region (Sec. 3.2.3).
    pub void_ratio: f64,
    /// Its standard error.
    pub void_ratio_err: f64,
    /// σz of the region, contact + kinetic (Eq. 3.5), Pa.
    pub sigma_z: f64,
    /// Its standard error, Pa.
    pub sigma_z_err: f64,
    /// τxz of the region, Pa.
    pub tau_xz: f64,
    /// Its standard error, Pa.
    pub tau_xz_err: f64,
    /// μ = τxz/σz.
    pub mu: f64,
    /// Its standard error.
    pub mu_err: f64,
    /// γ̇ from the central layers, 1/s.
    pub shear_rate: f64,
    /// Its standard error, 1/s.
    pub shear_rate_err: f64,
    /// γ̇d, m/s.
    pub shear_velocity: f64,
    /// Its standard error, m/s.
    pub shear_velocity_err: f64,
    /// I = γ̇d √(ρ/σz).
    pub inertial_number: f64,
    /// Its standard error.
    pub inertial_number_err: f64,
    /// Sa⁻¹ = σz/(ρ (γ̇d)²) (Eq. 3.8).
    pub inverse_savage: f64,
    /// Its standard error.
    pub inverse_savage_err: f64,
    /// T = (⟨u′²_x⟩ + ⟨u²_y⟩ + ⟨u²_z⟩)/3 (Eq. 3.6e–g), m²/s².
    pub granular_temperature: f64,
    /// Its standard error, m²/s².
    pub granular_temperature_err: f64,
    /// Coordination number in the region.
    pub coordination_number: f64,
    /// Its standard error.
    pub coordination_number_err: f64,
    /// Sliding fraction in the region.
    pub sliding_fraction: f64,
    /// Its standard error.
    pub sliding_fraction_err: f64,
    /// Start of the averaging window, s since the start of shearing.
    pub steady_state_time: f64,
    /// Total simulated time (all phases), s.
    pub simulated_time: f64,
    /// Whether the drift test found a steady state (false: the last half was averaged).
    pub steady_state_found: bool,
    /// Whether every block average reached its plateau (Lee et al. 2011).
    pub errors_converged: bool,
    /// The quantities whose blocking did not reach a plateau (their `_err` is then a lower
    /// bound: average longer).
    pub unconverged_errors: Vec<String>,
    /// Length of the averaging window, s.
    pub averaging_time: f64,
    /// Time since the start of shearing, s.
    pub shearing_time: f64,
    /// Records averaged.
    pub records_averaged: usize,
    /// Cell void ratio (App. A.1 `Void_R`).
    pub void_ratio_cell: f64,
    /// Its standard error.
    pub void_ratio_cell_err: f64,
    /// Void ratio of App. A.1's measurement sphere (what the thesis's tables report).
    pub void_ratio_sphere: f64,
    /// Its standard error.
    pub void_ratio_sphere_err: f64,
    /// Mean x-velocity of the flowing spheres, m/s.
    pub flow_velocity: f64,
    /// Its standard error, m/s.
    pub flow_velocity_err: f64,
    /// Solid fraction of the region.
    pub solid_fraction: f64,
    /// Its standard error.
    pub solid_fraction_err: f64,
    /// The applied (prescribed) σz, Pa.
    pub sigma_z_applied: f64,
    /// σz on the top layer from the flowing spheres, Pa.
    pub sigma_z_wall: f64,
    /// Its standard error, Pa.
    pub sigma_z_wall_err: f64,
    /// σz on the bottom layer, Pa.
    pub sigma_z_bottom: f64,
    /// Its standard error, Pa.
    pub sigma_z_bottom_err: f64,
    /// σz the servo measured, Pa.
    pub sigma_z_servo: f64,
    /// Its standard error, Pa.
    pub sigma_z_servo_err: f64,
    /// Contact part of σz in the region, Pa.
    pub sigma_z_contact: f64,
    /// Its standard error, Pa.
    pub sigma_z_contact_err: f64,
    /// Kinetic part of σz in the region, Pa.
    pub sigma_z_kinetic: f64,
    /// Its standard error, Pa.
    pub sigma_z_kinetic_err: f64,
    /// τxz on the bottom layer, Pa.
    pub tau_xz_wall: f64,
    /// Its standard error, Pa.
    pub tau_xz_wall_err: f64,
    /// Shear rate from the region's velocity fit, 1/s.
    pub shear_rate_region: f64,
    /// Its standard error, 1/s.
    pub shear_rate_region_err: f64,
    /// √⟨u′²_x⟩ of the central layers (Eq. 3.6e), m/s.
    pub fluctuation_velocity_x: f64,
    /// √⟨u²_y⟩ (Eq. 3.6f), m/s.
    pub fluctuation_velocity_y: f64,
    /// √⟨u²_z⟩ (Eq. 3.6g), m/s.
    pub fluctuation_velocity_z: f64,
    /// Nominal diameter d, m.
    pub diameter: f64,
    /// Particle density ρ, kg/m³.
    pub density: f64,
    /// Bottom velocity, m/s.
    pub bottom_velocity: f64,
    /// Time step, s.
    pub time_step: f64,
    /// Engine steps.
    pub steps: u64,
    /// Flowing spheres.
    pub particles: usize,
    /// Layers of the profile.
    pub layers: usize,
}

impl PlaneShearCell {
    /// Builds the cell (boundary layers and the flowing spheres at half size); nothing is
    /// stepped yet.
    pub fn new(config: PlaneShearConfig) -> Result<Self, DemError> {
        config.validate()?;
        let c = &config.cell;
        let d = c.diameter;
        let (lx, ly) = (c.cells_x as f64 * d, c.cells_y as f64 * d);
        let lz = c.height * d;
        let domain = Domain { lo: [0.0; 3], hi: [lx, ly, lz], periodic: [true, true, false] };
        let mut sc = SimConfig::new(domain, config.material, d);
        sc.contact =
            ContactModel::HertzMindlin { damping: config.contact.damping, mixing: config.contact.mixing };
        sc.skin = config.procedure.skin * d;
        let mut sim = Simulation::new(sc)?;
        let r = 0.5 * d;
        let bottom = sim.add_group("bottom", Motion::Prescribed, [0.5 * lx, 0.5 * ly, r]);
        let top = sim.add_group("top", Motion::Prescribed, [0.5 * lx, 0.5 * ly, lz - r]);
        for (g, z) in [(bottom, r), (top, lz - r)] {
            for j in 0..c.cells_y {
                for i in 0..c.cells_x {
                    let mut s = ParticleSpec::new([(i as f64 + 0.5) * d, (j as f64 + 0.5) * d, z], r);
                    s.group = g;
                    sim.add_particle(s)?;
                }
            }
        }
        let classes = config.size_classes();
        let full: Vec<SizeClass> = classes.clone();
        let half: Vec<SizeClass> =
            classes.iter().map(|k| SizeClass { diameter: 0.5 * k.diameter, count: k.count }).collect();
        let flow_volume: f64 =
            full.iter().map(|k| k.count as f64 * std::f64::consts::PI / 6.0 * k.diameter.powi(3)).sum();
        let region_volume = lx * ly * (lz - 2.0 * d);
        let fill = flow_volume / region_volume;
        if fill > 0.64 {
            return Err(DemError::InvalidSetup(format!(
                "{} flowing spheres fill {:.3} of the free height at full size (more than random close packing, 0.64): raise cell.height = {} or lower cell.particles",
                c.particles, fill, c.height
            )));
        }
        let placed = random_packing(&domain, [0.0, 0.0, d], [lx, ly, lz - d], &half, 0.0, c.seed, 1_000_000)?;
        let mut flow_ids = Vec::with_capacity(placed.len());
        let mut full_radius = Vec::with_capacity(placed.len());
        for p in &placed {
            // Added at full size to take the time step of the grown packing, then shrunk.
            let k = sim.add_particle(ParticleSpec::new(p.position, 2.0 * p.radius))?;
            flow_ids.push(sim.particles.id[k]);
            full_radius.push(2.0 * p.radius);
        }
        match config.procedure.time_step {
            Some(dt) => sim.set_time_step(dt)?,
            None => {
                sim.set_time_step_from_safety_factor(config.procedure.safety_factor)?;
            }
        }
        for (&id, &rf) in flow_ids.iter().zip(&full_radius) {
            let k = sim.index_of(id).expect("just added");
            sim.set_radius(k, 0.5 * rf)?;
        }
        let area = lx * ly;
        let n_top = c.cells_x * c.cells_y;
        let solids_volume = flow_volume + n_top as f64 * std::f64::consts::PI / 6.0 * d * d * d;
        let layer_mass: f64 = sim.group_members(top).iter().map(|&k| sim.particles.mass[k as usize]).sum();
        let (e_star, _) = effective_moduli(&config.material, Some(&config.material), config.contact.mixing);
        let servo = StressServo::new(
            config.control.servo,
            config.control.sigma_z,
            area,
            layer_mass,
            n_top,
            r,
            e_star,
        )?;
        let dmax = full.iter().map(|k| k.diameter).fold(0.0, f64::max);
        let geometry = Geometry { d, area, dmax, solids_volume, sign: config.shear.bottom_velocity.signum() };
        let state = CellState {
            config,
            geometry,
            bottom,
            top,
            phase: Phase::Growth,
            phase_steps: 0,
            flow_ids,
            full_radius,
            servo,
            volume_start: 0.0,
            volume_target: None,
            shear_start_time: f64::NAN,
            layers: None,
            records: Vec::new(),
            first_shear_record: 0,
            acc: Accumulator::default(),
            steady_start: None,
            steady_found: false,
            last_check: 0,
        };
        Ok(Self { sim, state })
    }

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

    /// Steps of one record.
    pub fn record_steps(&self) -> u64 {
        self.state.config.measure.sample_every * self.state.config.measure.record_samples
    }

    /// Changes the run-length keys (`min_shear_time`, `min_average_time`, `max_shear_time`),
    /// e.g. to extend a finished or resumed run; a finished run whose window no longer
    /// satisfies them continues shearing.
    pub fn set_run_length(&mut self, shear: &ShearSection) -> Result<(), DemError> {
        let mut cfg = self.state.config.clone();
        cfg.shear.min_shear_time = shear.min_shear_time;
        cfg.shear.min_average_time = shear.min_average_time;
        cfg.shear.max_shear_time = shear.max_shear_time;
        cfg.validate()?;
        let changed = cfg.shear != self.state.config.shear;
        self.state.config = cfg;
        if changed && self.state.phase == Phase::Done {
            self.state.phase = Phase::Shearing;
            self.state.steady_start = None;
            self.state.steady_found = false;
            self.state.last_check = 0;
            self.check_finished();
        }
        Ok(())
    }

    fn growth_total(&self) -> u64 {
        self.state.config.procedure.growth_stages as u64 * self.state.config.procedure.growth_steps
    }

    fn ramp_total(&self) -> u64 {
        self.state.config.shear.increments as u64 * self.state.config.shear.increment_steps
    }

    /// Records at the full velocity needed for a time `t` (s).
    fn records_for(&self, t: f64) -> usize {
        (t / (self.sim.time_step() * self.record_steps() as f64)).ceil() as usize
    }

    /// Where the run stands (for progress bars).
    pub fn progress(&self) -> Progress {
        let pre = self.growth_total() + self.state.config.procedure.consolidation_steps + self.ramp_total();
        let min_steps = self.records_for(self.state.config.shear.min_shear_time) as u64 * self.record_steps();
        let step = self.sim.step_count();
        let est = if self.state.phase == Phase::Done {
            step
        } else {
            (pre + min_steps).max(step + self.record_steps())
        };
        Progress { phase: self.state.phase, step, estimated_total_steps: est, shear_time: self.shear_time() }
    }

    /// Time since the start of shearing; before it, counted back from the planned start.
    fn shear_time(&self) -> f64 {
        if self.state.shear_start_time.is_nan() {
            let pre = self.growth_total() + self.state.config.procedure.consolidation_steps;
            self.sim.time() - pre as f64 * self.sim.time_step()
        } else {
            self.sim.time() - self.state.shear_start_time
        }
    }

    /// Advances up to `max_steps` steps (fewer when the run finishes).
    pub fn advance(&mut self, max_steps: u64) -> Result<(), DemError> {
        for _ in 0..max_steps {
            if self.state.phase == Phase::Done {
                break;
            }
            self.step_once()?;
        }
        Ok(())
    }

    /// Runs to the end.
    pub fn run_to_end(&mut self) -> Result<Summary, DemError> {
        while !self.is_finished() {
            self.advance(10_000)?;
        }
        self.summary()
    }

    fn set_bottom(&mut self, v: f64) -> Result<(), DemError> {
        self.sim.set_group_velocity(self.state.bottom, [v, 0.0, 0.0], [0.0; 3])
    }

    fn top_z(&self) -> f64 {
        self.sim.groups()[self.state.top as usize].center[2]
    }

    fn step_once(&mut self) -> Result<(), DemError> {
        match self.state.phase {
            Phase::Growth => self.growth_step(),
            Phase::Consolidation | Phase::Ramp | Phase::Shearing => self.controlled_step(),
            Phase::Done => Ok(()),
        }
    }

    fn growth_step(&mut self) -> Result<(), DemError> {
        let gs = self.state.config.procedure.growth_steps;
        let stages = self.state.config.procedure.growth_stages as u64;
        if self.state.phase_steps.is_multiple_of(gs) {
            let stage = self.state.phase_steps / gs + 1;
            let f = 0.5 + 0.5 * stage as f64 / stages as f64;
            for (&id, &rf) in self.state.flow_ids.iter().zip(&self.state.full_radius) {
                let k = self.sim.index_of(id).expect("flowing sphere");
                self.sim.set_radius(k, if stage == stages { rf } else { f * rf })?;
            }
        }
        self.sim.step()?;
        self.state.phase_steps += 1;
        if self.state.phase_steps.is_multiple_of(gs) {
            for k in 0..self.sim.particles.len() {
                if self.sim.is_free(k) {
                    self.sim.particles.velocity[k] = [0.0; 3];
                    self.sim.particles.spin[k] = [0.0; 3];
                }
            }
            if self.state.phase_steps == gs * stages {
                self.check_contained()?;
                self.state.servo.observe(&self.sim, self.state.top);
                self.start_phase(Phase::Consolidation);
                if self.state.config.procedure.consolidation_steps == 0 {
                    self.start_ramp();
                }
            }
        }
        Ok(())
    }

    fn check_contained(&self) -> Result<(), DemError> {
        let d = self.state.geometry.d;
        let ztop = self.top_z();
        for k in 0..self.sim.particles.len() {
            if self.sim.is_free(k) {
                let z = self.sim.particles.position[k][2];
                if !(z > 0.5 * d && z < ztop && z.is_finite()) {
                    return Err(DemError::InvalidSetup(format!(
                        "sphere {} left the cell during growth (z = {z} m): lower cell.particles or raise procedure.growth_stages",
                        self.sim.particles.id[k]
                    )));
                }
            }
        }
        Ok(())
    }

    fn start_phase(&mut self, phase: Phase) {
        self.state.phase = phase;
        self.state.phase_steps = 0;
        self.state.acc = Accumulator::default();
    }

    fn start_ramp(&mut self) {
        self.state.shear_start_time = self.sim.time();
        self.state.volume_start = self.top_z();
        if self.state.config.control.mode == ControlMode::Volume {
            self.state.volume_target = Some(match self.state.config.control.void_ratio {
                // Void_R = (A (H − d) − V_s)/V_s ⇒ H = d + V_s/(A v_s); the layer centre is H − d/2.
                Some(e) => {
                    let g = &self.state.geometry;
                    g.d + g.solids_volume / (g.area * solid_fraction(e)) - 0.5 * g.d
                }
                None => self.top_z(),
            });
        }
        self.start_phase(Phase::Ramp);
    }

    fn start_shearing(&mut self) -> Result<(), DemError> {
        let g = self.state.geometry;
        let ex = self.state.config.measure.exclude_layers;
        let free = self.top_z() - 0.5 * g.d - g.d;
        let count = (free / g.dmax).floor().max(0.0) as usize;
        if count < 2 * ex + 2 {
            return Err(DemError::InvalidSetup(format!(
                "the sheared gap holds {count} layers of d_max; measure.exclude_layers = {ex} leaves fewer than 2 central layers for the shear rate (raise cell.height)"
            )));
        }
        self.state.layers = Some(Layers { base: g.d, thickness: g.dmax, count, area: g.area });
        self.start_phase(Phase::Shearing);
        self.state.first_shear_record = self.state.records.len();
        Ok(())
    }

    fn controlled_step(&mut self) -> Result<(), DemError> {
        let shear = self.state.config.shear;
        let v = shear.bottom_velocity;
        let phase = self.state.phase;
        let bottom_v = match phase {
            Phase::Ramp => {
                let k = self.state.phase_steps / shear.increment_steps + 1;
                v * k as f64 / shear.increments as f64
            }
            Phase::Shearing => v,
            _ => 0.0,
        };
        self.set_bottom(bottom_v)?;
        let top = self.state.top;
        let servo_on = phase == Phase::Consolidation || self.state.config.control.mode == ControlMode::Stress;
        if servo_on {
            self.state.servo.before_step(&mut self.sim, top)?;
        } else {
            let vz = match (phase, self.state.volume_target) {
                (Phase::Ramp, Some(target)) => {
                    (target - self.state.volume_start) / (self.ramp_total() as f64 * self.sim.time_step())
                }
                _ => 0.0,
            };
            self.sim.set_group_velocity(top, [0.0, 0.0, vz], [0.0; 3])?;
        }
        self.sim.step()?;
        if servo_on {
            self.state.servo.after_step(&self.sim, top);
        } else {
            self.state.servo.observe(&self.sim, top);
        }
        self.state.phase_steps += 1;
        if self.state.phase_steps.is_multiple_of(self.state.config.measure.sample_every) {
            self.take_sample(bottom_v);
        }
        match self.state.phase {
            Phase::Consolidation
                if self.state.phase_steps >= self.state.config.procedure.consolidation_steps =>
            {
                self.start_ramp()
            }
            Phase::Ramp if self.state.phase_steps >= self.ramp_total() => self.start_shearing()?,
            _ => {}
        }
        Ok(())
    }

    fn take_sample(&mut self, bottom_v: f64) {
        let g = self.state.geometry;
        let m = &self.state.config.measure;
        let zl = self.top_z();
        let r = 0.5 * g.d;
        let h = zl + r;
        let slab =
            Slab { lo: g.d + m.region_margin * g.dmax, hi: zl - r - m.region_margin * g.dmax, area: g.area };
        let ms = measure_slab(&self.sim, &slab);
        let st = ms.stress();
        let ft = self.sim.group_load(self.state.top).force;
        let fb = self.sim.group_load(self.state.bottom).force;
        let s = g.sign;
        let p = &self.sim.particles;
        let (mut ke, mut mass, mut mom) = (0.0, 0.0, 0.0);
        for k in 0..p.len() {
            if self.sim.is_free(k) {
                let u = p.velocity[k];
                ke += 0.5 * p.mass[k] * (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
                mass += p.mass[k];
                mom += p.mass[k] * u[0];
            }
        }
        let dom = self.sim.config().domain.lengths();
        let sphere_r = (0.5 * h - g.d).min(0.5 * dom[0].min(dom[1]));
        let vs_sphere = sphere_solid_fraction(&self.sim, [0.5 * dom[0], 0.5 * dom[1], 0.5 * h], sphere_r);
        let obs = Observables {
            top_height: h,
            void_ratio_cell: void_ratio(g.solids_volume / (g.area * (h - g.d))),
            solid_fraction: ms.solid_fraction,
            void_ratio: void_ratio(ms.solid_fraction),
            void_ratio_sphere: void_ratio(vs_sphere),
            sigma_xx: st[0][0],
            sigma_yy: st[1][1],
            sigma_z: st[2][2],
            sigma_z_contact: ms.contact_stress[2][2],
            sigma_z_kinetic: ms.kinetic_stress[2][2],
            tau_xz: s * st[0][2],
            sigma_z_wall: ft[2] / g.area,
            sigma_z_bottom: -fb[2] / g.area,
            sigma_z_servo: self.state.servo.measured_stress,
            tau_xz_wall: -s * fb[0] / g.area,
            tau_xz_top: s * ft[0] / g.area,
            shear_rate_region: -s * ms.velocity_gradient,
            coordination_number: ms.coordination_number(),
            sliding_fraction: ms.sliding_fraction(),
            kinetic_energy: ke,
            flow_velocity: s * mom / mass,
            top_velocity: self.state.servo.layer_velocity,
        };
        let shear_time = self.shear_time();
        let acc = &mut self.state.acc;
        acc.obs.add_scaled(&obs, 1.0);
        acc.samples += 1;
        if self.state.phase == Phase::Shearing
            && let Some(layers) = &self.state.layers
        {
            if acc.layers.len() != layers.count {
                acc.layers = vec![LayerSums::default(); layers.count];
            }
            layers.accumulate(&self.sim, &mut acc.layers);
        }
        if acc.samples == m.record_samples {
            let mut mean = Observables::default();
            mean.add_scaled(&acc.obs, 1.0 / acc.samples as f64);
            let rec = Record {
                time: self.sim.time(),
                shear_time,
                phase: self.state.phase,
                bottom_velocity: bottom_v,
                obs: mean,
                layers: std::mem::take(&mut acc.layers),
            };
            self.state.acc = Accumulator::default();
            self.state.records.push(rec);
            if self.state.phase == Phase::Shearing {
                self.check_finished();
            }
        }
    }

    fn shear_records(&self) -> &[Record] {
        &self.state.records[self.state.first_shear_record..]
    }

    fn max_records(&self) -> usize {
        let s = &self.state.config.shear;
        self.records_for(s.max_shear_time.unwrap_or(4.0 * s.min_shear_time))
    }

    /// Ends the run when the minimum shearing time is done and a steady window is found.
    fn check_finished(&mut self) {
        let n = self.shear_records().len();
        let s = self.state.config.shear;
        let need = self.records_for(s.min_shear_time);
        if n < need {
            return;
        }
        let min_window = self.records_for(s.min_average_time);
        let interval = (min_window / 8).max(1);
        if n < self.state.last_check + interval && n < self.max_records() {
            return;
        }
        self.state.last_check = n;
        let recs = self.shear_records();
        let col = |f: fn(&Observables) -> f64| -> Vec<f64> { recs.iter().map(|r| f(&r.obs)).collect() };
        let series = [
            col(|o| o.void_ratio_cell),
            col(|o| o.sigma_z),
            col(|o| o.tau_xz),
            col(|o| o.shear_rate_region),
            col(|o| o.flow_velocity),
        ];
        let refs: Vec<&[f64]> = series.iter().map(|v| v.as_slice()).collect();
        if let Some(start) = steady_start(&refs, 0, interval, min_window, &self.state.config.measure.drift) {
            self.state.steady_start = Some(start);
            self.state.steady_found = true;
            self.state.phase = Phase::Done;
        } else if n >= self.max_records() {
            self.state.steady_start = Some(n / 2);
            self.state.steady_found = false;
            self.state.phase = Phase::Done;
        }
    }

    /// The averaging window: the steady records (or, before the end, the last half).
    fn window(&self) -> &[Record] {
        let recs = self.shear_records();
        let s = self.state.steady_start.unwrap_or(recs.len() / 2).min(recs.len());
        &recs[s..]
    }

    /// Time-and-sphere averaged layer profiles over the averaging window (Eq. 3.6a–d, 3.11).
    pub fn profiles(&self) -> Vec<LayerProfile> {
        let Some(layers) = &self.state.layers else { return Vec::new() };
        let sums = window_sums(self.window(), layers.count);
        sums.iter().enumerate().map(|(l, s)| layers.profile(l, s)).collect()
    }

    /// Index range of the central layers.
    pub fn central_layers(&self) -> std::ops::Range<usize> {
        let ex = self.state.config.measure.exclude_layers;
        let n = self.state.layers.map_or(0, |l| l.count);
        ex.min(n)..n.saturating_sub(ex)
    }

    /// The steady-state results (module documentation). Errors when no full-velocity record
    /// exists yet.
    pub fn summary(&self) -> Result<Summary, DemError> {
        let win = self.window();
        let layers =
            self.state.layers.ok_or_else(|| DemError::InvalidSetup("no shearing records yet".into()))?;
        if win.len() < 2 {
            return Err(DemError::InvalidSetup(format!(
                "{} record(s) at the full velocity: too few to average",
                win.len()
            )));
        }
        let g = self.state.geometry;
        let cfg = &self.state.config;
        let central = self.central_layers();
        let zc: Vec<f64> = central.clone().map(|l| layers.center(l)).collect();
        let mut unconverged: Vec<&'static str> = Vec::new();
        let mut named = |name: &'static str, x: &[f64]| -> BlockStats {
            let b = block_average(x);
            if !b.converged {
                unconverged.push(name);
            }
            b
        };
        let col = |f: fn(&Observables) -> f64| -> Vec<f64> { win.iter().map(|r| f(&r.obs)).collect() };
        // Layer-based estimators: window sums, then record by record with the window's means.
        let sums = window_sums(win, layers.count);
        let means: Vec<f64> = central.clone().map(|l| sums[l].mux / sums[l].mass).collect();
        let (slope, _) = linear_fit(&zc, &means);
        let shear_rate = -g.sign * slope;
        let fl = central_fluctuations(&sums[central.clone()], &means);
        let temperature = (fl[0] + fl[1] + fl[2]) / 3.0;
        let mut rate_r = Vec::with_capacity(win.len());
        let mut temp_r = Vec::with_capacity(win.len());
        for r in win {
            let m: Vec<f64> = central.clone().map(|l| r.layers[l].mux / r.layers[l].mass).collect();
            rate_r.push(-g.sign * linear_fit(&zc, &m).0);
            let f = central_fluctuations(&r.layers[central.clone()], &means);
            temp_r.push((f[0] + f[1] + f[2]) / 3.0);
        }
        let rate = named("shear_rate", &rate_r);
        let temp = named("granular_temperature", &temp_r);
        let sz = named("sigma_z", &col(|o| o.sigma_z));
        let tau = named("tau_xz", &col(|o| o.tau_xz));
        let e = named("void_ratio", &col(|o| o.void_ratio));
        let ecell = named("void_ratio_cell", &col(|o| o.void_ratio_cell));
        let esph = named("void_ratio_sphere", &col(|o| o.void_ratio_sphere));
        let flow = named("flow_velocity", &col(|o| o.flow_velocity));
        let vs = named("solid_fraction", &col(|o| o.solid_fraction));
        let cn = named("coordination_number", &col(|o| o.coordination_number));
        let sf = named("sliding_fraction", &col(|o| o.sliding_fraction));
        let szw = named("sigma_z_wall", &col(|o| o.sigma_z_wall));
        let szb = named("sigma_z_bottom", &col(|o| o.sigma_z_bottom));
        let szs = named("sigma_z_servo", &col(|o| o.sigma_z_servo));
        let szc = named("sigma_z_contact", &col(|o| o.sigma_z_contact));
        let szk = named("sigma_z_kinetic", &col(|o| o.sigma_z_kinetic));
        let tw = named("tau_xz_wall", &col(|o| o.tau_xz_wall));
        let rr = named("shear_rate_region", &col(|o| o.shear_rate_region));
        let rho = cfg.material.density;
        let sv = shear_rate * g.d;
        let mu = tau.mean / sz.mean;
        let inertial = inertial_number(sv, rho, sz.mean);
        let inv_sa = inverse_savage_number(sv, rho, sz.mean);
        // Delta method record by record: relative changes of the inputs.
        let lin = |f: &dyn Fn(f64, f64, f64) -> f64| -> Vec<f64> {
            win.iter()
                .zip(&rate_r)
                .map(|(r, &gr)| {
                    f(
                        (r.obs.tau_xz - tau.mean) / tau.mean,
                        (r.obs.sigma_z - sz.mean) / sz.mean,
                        (gr - shear_rate) / shear_rate,
                    )
                })
                .collect()
        };
        let mu_s = named("mu", &lin(&|dt, ds, _| mu * (dt - ds)));
        let i_s = named("inertial_number", &lin(&|_, ds, dg| inertial * (dg - 0.5 * ds)));
        let sa_s = named("inverse_savage", &lin(&|_, ds, dg| inv_sa * (ds - 2.0 * dg)));
        let rec_time = self.sim.time_step() * self.record_steps() as f64;
        let start = self.shear_records().len() - win.len();
        let ramp_time = self.ramp_total() as f64 * self.sim.time_step();
        Ok(Summary {
            void_ratio: e.mean,
            void_ratio_err: e.std_err,
            sigma_z: sz.mean,
            sigma_z_err: sz.std_err,
            tau_xz: tau.mean,
            tau_xz_err: tau.std_err,
            mu,
            mu_err: mu_s.std_err,
            shear_rate,
            shear_rate_err: rate.std_err,
            shear_velocity: sv,
            shear_velocity_err: rate.std_err * g.d,
            inertial_number: inertial,
            inertial_number_err: i_s.std_err,
            inverse_savage: inv_sa,
            inverse_savage_err: sa_s.std_err,
            granular_temperature: temperature,
            granular_temperature_err: temp.std_err,
            coordination_number: cn.mean,
            coordination_number_err: cn.std_err,
            sliding_fraction: sf.mean,
            sliding_fraction_err: sf.std_err,
            steady_state_time: ramp_time + start as f64 * rec_time,
            simulated_time: self.sim.time(),
            steady_state_found: self.state.steady_found,
            errors_converged: unconverged.is_empty(),
            unconverged_errors: unconverged.iter().map(|s| s.to_string()).collect(),
            averaging_time: win.len() as f64 * rec_time,
            shearing_time: self.shear_time(),
            records_averaged: win.len(),
            void_ratio_cell: ecell.mean,
            void_ratio_cell_err: ecell.std_err,
            void_ratio_sphere: esph.mean,
            void_ratio_sphere_err: esph.std_err,
            flow_velocity: flow.mean,
            flow_velocity_err: flow.std_err,
            solid_fraction: vs.mean,
            solid_fraction_err: vs.std_err,
            sigma_z_applied: cfg.control.sigma_z,
            sigma_z_wall: szw.mean,
            sigma_z_wall_err: szw.std_err,
            sigma_z_bottom: szb.mean,
            sigma_z_bottom_err: szb.std_err,
            sigma_z_servo: szs.mean,
            sigma_z_servo_err: szs.std_err,
            sigma_z_contact: szc.mean,
            sigma_z_contact_err: szc.std_err,
            sigma_z_kinetic: szk.mean,
            sigma_z_kinetic_err: szk.std_err,
            tau_xz_wall: tw.mean,
            tau_xz_wall_err: tw.std_err,
            shear_rate_region: rr.mean,
            shear_rate_region_err: rr.std_err,
            fluctuation_velocity_x: fl[0].sqrt(),
            fluctuation_velocity_y: fl[1].sqrt(),
            fluctuation_velocity_z: fl[2].sqrt(),
            diameter: g.d,
            density: rho,
            bottom_velocity: cfg.shear.bottom_velocity,
            time_step: self.sim.time_step(),
            steps: self.sim.step_count(),
            particles: self.state.flow_ids.len(),
            layers: layers.count,
        })
    }

    /// Serialises the engine, the controllers and every record (restorable bit for bit), with
    /// an opaque caller blob.
    pub fn to_checkpoint(&self, extra: &[u8]) -> Result<Vec<u8>, DemError> {
        let blob =
            postcard::to_allocvec(&(&self.state, extra)).map_err(|e| DemError::Checkpoint(e.to_string()))?;
        checkpoint::to_bytes(&self.sim, &blob)
    }

    /// Restores a cell (and the caller blob) from [`PlaneShearCell::to_checkpoint`] bytes.
    pub fn from_checkpoint(bytes: &[u8]) -> Result<(Self, Vec<u8>), DemError> {
        let (sim, blob) = checkpoint::from_bytes(bytes)?;
        let (state, extra): (CellState, Vec<u8>) = postcard::from_bytes(&blob)
            .map_err(|e| DemError::Checkpoint(format!("plane-shear state: {e}")))?;
        Ok((Self { sim, state }, extra))
    }
}

/// Layer sums of a window of records, layer by layer.
fn window_sums(win: &[Record], count: usize) -> Vec<LayerSums> {
    let mut sums = vec![LayerSums::default(); count];
    for r in win {
        for (s, x) in sums.iter_mut().zip(&r.layers) {
            s.add(x);
        }
    }
    sums
}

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
