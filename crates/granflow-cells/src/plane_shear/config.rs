//! The cell's configuration (the `[cell]`, `[contact]`, `[control]`, `[shear]`, `[procedure]`,
//! `[measure]` and `[material]` tables of a plane-shear TOML file) and its validation.

use serde::{Deserialize, Serialize};

use crate::servo::ServoParams;
use crate::steady::DriftTest;
use granflow_dem::contact::HertzDamping;
use granflow_dem::contact::hertz::check_calibrated_restitution;
use granflow_dem::error::{DemError, check_range};
use granflow_dem::insertion::SizeClass;
use granflow_dem::material::{Material, Mixing};
use granflow_dem::problems::app_a1_size_classes;

/// Fewest records the shortest averaging window (`shear.min_average_time`) must hold: fewer give
/// no standard error at all (the thesis-length windows hold hundreds; the block averaging flags
/// windows too short for a converged error in `unconverged_errors`).
pub const MIN_WINDOW_RECORDS: usize = 4;

/// Most steps of shearing one run may take (`shear.max_shear_time` / Δt).
pub const MAX_SHEAR_STEPS: u64 = 10_000_000_000;

/// Largest `cell.height`, in units of d: 10⁴ d is a thousand times the thesis's 10 d cell and
/// beyond any plane-shear cell in the literature (a 1e308 height overflowed the allocations of
/// the neighbour search).
pub const MAX_HEIGHT: f64 = 1e4;
/// Largest `cell.cells_x` and `cell.cells_y` (boundary spheres per row): 1000 d.
pub const MAX_CELLS_PER_SIDE: usize = 1000;
/// Largest `cell.cells_x × cell.cells_y`: 10⁵ boundary spheres per layer (2·10⁵ in both),
/// checked before a single one is allocated (the thesis's cell has 81).
pub const MAX_CELLS_XY: usize = 100_000;
/// Largest `control.void_ratio`: e = 10 is a solid fraction of 0.09, far more dilute than any
/// sheared granular cell (the thesis's cells run at e ≈ 0.6–1.0); a huge e moved the top layer
/// out to an unbounded height.
pub const MAX_VOID_RATIO: f64 = 10.0;
/// Smallest `control.sigma_z`, Pa: one millipascal is below the weight per area of a single
/// layer of 1 µm grains of the lightest accepted material; smaller values are no stress control.
pub const MIN_SIGMA_Z: f64 = 1e-3;
/// Largest `control.sigma_z` as a fraction of `material.youngs_modulus`: at σz = E/10 the Hertz
/// overlaps are δ/d ≈ (σz/E)^(2/3) ≈ 0.2, beyond the range of the contact law.
pub const MAX_SIGMA_Z_OVER_E: f64 = 0.1;
/// Largest |`shear.bottom_velocity`| × Δt, in units of d: a tenth of a diameter per step, the
/// most a contact can be resolved with (checked once the time step is known).
pub const MAX_BOTTOM_STEP_OVER_D: f64 = 0.1;
/// Smallest |`shear.bottom_velocity`| × `shear.max_shear_time`, in units of d: the bottom must
/// travel at least 1 % of a diameter while shearing (less is a strain of below 10⁻³ of the
/// cell: no shear flow to measure).
pub const MIN_BOTTOM_TRAVEL_OVER_D: f64 = 0.01;
/// Smallest `control.servo.relaxation_factor`: below 10⁻³ the servo corrects less than a
/// thousandth of its error per step and the stress control is effectively off.
pub const MIN_RELAXATION_FACTOR: f64 = 1e-3;
/// Largest `measure.drift.z`: z = 10 combined standard errors accepts any drift a finite run
/// can show (z = 2 is a 95 % test).
pub const MAX_DRIFT_Z: f64 = 10.0;
/// Range of `measure.drift.relative_tolerance`: below 10⁻⁹ the floor is smaller than the
/// round-off of the averaged observables (a deterministic series then never passes); above 1 a
/// difference larger than the mean itself would count as steady.
pub const DRIFT_RELATIVE_TOLERANCE_RANGE: (f64, f64) = (1e-9, 1.0);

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

pub(crate) fn nine() -> usize {
    9
}
pub(crate) fn ten() -> f64 {
    10.0
}
pub(crate) fn default_particles() -> usize {
    APP_A1_PARTICLES
}
pub(crate) fn one_u64() -> u64 {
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

pub(crate) fn three() -> u32 {
    3
}
pub(crate) fn default_increment_steps() -> u64 {
    7500
}
pub(crate) fn four() -> f64 {
    4.0
}
pub(crate) fn one_f64() -> f64 {
    1.0
}
pub(crate) fn two_f64() -> f64 {
    2.0
}

/// Set-up and time step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProcedureSection {
    /// Δt as a fraction of the Rayleigh step, in (0, 1] (App. A.1 `Safety_fac` 0.25).
    #[serde(default = "quarter")]
    pub safety_factor: f64,
    /// Or an explicit Δt, s (overrides `safety_factor`); at most the critical step unless
    /// `allow_large_time_step`.
    #[serde(default)]
    pub time_step: Option<f64>,
    /// Accept an explicit `time_step` above the critical one (default false).
    #[serde(default)]
    pub allow_large_time_step: bool,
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

pub(crate) fn quarter() -> f64 {
    0.25
}
pub(crate) fn twenty() -> u32 {
    20
}
pub(crate) fn two_hundred() -> u64 {
    200
}
pub(crate) fn five_thousand() -> u64 {
    5000
}
pub(crate) fn tenth() -> f64 {
    0.1
}

impl Default for ProcedureSection {
    fn default() -> Self {
        Self {
            safety_factor: 0.25,
            time_step: None,
            allow_large_time_step: false,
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

pub(crate) fn ten_u64() -> u64 {
    10
}
pub(crate) fn sixteen() -> u64 {
    16
}
pub(crate) fn one_usize() -> usize {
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
        for (field, n) in [("cell.cells_x", c.cells_x), ("cell.cells_y", c.cells_y)] {
            if n > MAX_CELLS_PER_SIDE {
                return Err(DemError::OutOfRange {
                    field: field.into(),
                    value: n as f64,
                    expected: format!("[3, {MAX_CELLS_PER_SIDE}] boundary spheres per row"),
                });
            }
        }
        if c.cells_x * c.cells_y > MAX_CELLS_XY {
            return Err(DemError::InvalidSetup(format!(
                "cell.cells_x × cell.cells_y = {} × {} = {} boundary spheres per layer is more than the \
                 {MAX_CELLS_XY} a cell may have",
                c.cells_x,
                c.cells_y,
                c.cells_x * c.cells_y
            )));
        }
        check_range("cell.height", c.height, 2.0 + DMAX_OVER_D, MAX_HEIGHT, true, false)
            .map_err(|e| note(e, "(units of d; at most 10⁴ d)"))?;
        if c.particles == 0 {
            return Err(DemError::InvalidSetup("cell.particles = 0: at least one flowing sphere".into()));
        }
        self.material.validate("material")?;
        if self.contact.damping == HertzDamping::Calibrated {
            check_calibrated_restitution("material.restitution", self.material.restitution)?;
        }
        check_range(
            "control.sigma_z",
            self.control.sigma_z,
            MIN_SIGMA_Z,
            MAX_SIGMA_Z_OVER_E * self.material.youngs_modulus,
            false,
            false,
        )
        .map_err(|e| note(e, "Pa (at least 1 mPa, at most material.youngs_modulus / 10)"))?;
        if let Some(e) = self.control.void_ratio {
            check_range("control.void_ratio", e, 0.0, MAX_VOID_RATIO, true, false)?;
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
        if let Some(m) = s.max_shear_time {
            check_range("shear.max_shear_time", m, s.min_shear_time, f64::INFINITY, false, true)?;
        }
        // The averaging window must fit into the longest run.
        let max_time = s.max_shear_time.unwrap_or(4.0 * s.min_shear_time);
        check_range("shear.min_average_time", s.min_average_time, 0.0, max_time, true, false)
            .map_err(|e| note(e, "s (at most shear.max_shear_time, default 4 × shear.min_shear_time)"))?;
        let travel = s.bottom_velocity.abs() * max_time / self.cell.diameter;
        if travel < MIN_BOTTOM_TRAVEL_OVER_D {
            return Err(DemError::OutOfRange {
                field: "shear.bottom_velocity".into(),
                value: s.bottom_velocity,
                expected: format!(
                    "|v| × shear.max_shear_time ≥ {MIN_BOTTOM_TRAVEL_OVER_D} d: the bottom travels only \
                     {travel:.3e} d while shearing, no shear flow"
                ),
            });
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
        // The phases before shearing have their own end, bounded like the shearing itself.
        let set_up = u64::from(p.growth_stages)
            .saturating_mul(p.growth_steps)
            .saturating_add(p.consolidation_steps)
            .saturating_add(u64::from(s.increments).saturating_mul(s.increment_steps));
        if set_up > MAX_SHEAR_STEPS {
            return Err(DemError::InvalidSetup(format!(
                "procedure.growth_stages × procedure.growth_steps + procedure.consolidation_steps + \
                 shear.increments × shear.increment_steps = {set_up} steps before the measured shearing, \
                 more than the {MAX_SHEAR_STEPS} one run may take"
            )));
        }
        let m = &self.measure;
        if m.sample_every == 0 || m.record_samples == 0 {
            return Err(DemError::InvalidSetup(
                "measure.sample_every and measure.record_samples must be ≥ 1".into(),
            ));
        }
        if m.sample_every.saturating_mul(m.record_samples) > 1_000_000_000 {
            return Err(DemError::InvalidSetup(format!(
                "measure.sample_every × measure.record_samples = {} × {} is more than 10⁹ steps per record",
                m.sample_every, m.record_samples
            )));
        }
        // The region starts at least one d_max thick between the two margins (it thins as the
        // packing consolidates; a summary of an emptied region is refused at the end).
        let max_margin = 0.5 * ((self.cell.height - 2.0) / DMAX_OVER_D - 1.0);
        check_range("measure.region_margin", m.region_margin, 0.0, max_margin.max(0.0), false, false)?;
        check_range("measure.drift.z", m.drift.z, 0.0, MAX_DRIFT_Z, true, false)?;
        let (rlo, rhi) = DRIFT_RELATIVE_TOLERANCE_RANGE;
        check_range("measure.drift.relative_tolerance", m.drift.relative_tolerance, rlo, rhi, false, false)?;
        Ok(())
    }

    /// The flowing spheres' size classes: App. A.1's classes scaled by d / 0.04 m, counts scaled
    /// to `cell.particles` by largest remainders.
    pub fn size_classes(&self) -> Vec<SizeClass> {
        app_a1_classes(self.cell.diameter, self.cell.particles)
    }
}

/// Largest flowing diameter over d: 4 × 0.01104 m / 0.04 m (App. A.1's largest radius,
/// doubled by `ini rad mult 2`).
pub const DMAX_OVER_D: f64 = 0.04416 / 0.04;

/// Appends a note to the expected range of a [`DemError::OutOfRange`].
pub(crate) fn note(e: DemError, text: &str) -> DemError {
    match e {
        DemError::OutOfRange { field, value, expected } => {
            DemError::OutOfRange { field, value, expected: format!("{expected} {text}") }
        }
        e => e,
    }
}

/// The size distribution of App. A.1 (seven classes from 0.8125 d to 1.104 d at generation,
/// doubled by growth) for mean diameter `diameter` and `particles` spheres: the listing's counts
/// scaled to `particles` by largest remainders (exact for 750). The inclined-flow listing of
/// App. A.2 uses the same radii.
pub fn app_a1_classes(diameter: f64, particles: usize) -> Vec<SizeClass> {
    let classes = app_a1_size_classes(APP_A1_LISTING_MEAN_DIAMETER * diameter / APP_A1_NOMINAL_DIAMETER);
    let n = particles;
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
