//! The cell's configuration (the `[cell]`, `[material]`, `[contact]`, `[control]`, `[shear]`,
//! `[procedure]` and `[measure]` tables of a ring-shear TOML file) and its validation.

use serde::{Deserialize, Serialize};

use crate::plane_shear::{ContactSection, DMAX_OVER_D, note};
use crate::steady::DriftTest;
use granflow_dem::clump::ClumpReplacement;
use granflow_dem::contact::HertzDamping;
use granflow_dem::contact::hertz::check_calibrated_restitution;
use granflow_dem::error::{DemError, check_range};
use granflow_dem::insertion::SizeClass;
use granflow_dem::material::Material;

/// Most flowing spheres of one cell (the thesis's cells have 2,500–16,663; 10⁶ keeps every
/// allocation of the generation and the measurements bounded).
pub const MAX_PARTICLES: usize = 1_000_000;
/// Largest outer radius, in units of d (the thesis's largest cell, Table 3.3 case 3, has
/// R_o = 43.5 d): the plates hold about π (R_o/d)² spheres each, 1.3·10⁵ at 200 d, allocated
/// before anything runs.
pub const MAX_OUTER_RADIUS_OVER_D: f64 = 200.0;
/// Largest initial height, in units of d.
pub const MAX_HEIGHT_OVER_D: f64 = 1000.0;
/// Most steps of one run (all phases).
pub const MAX_STEPS: u64 = 10_000_000_000;
/// Fewest records the shortest averaging window must hold (the drift test compares two halves
/// of at least [`crate::steady::MIN_BLOCKS`] records each).
pub const MIN_WINDOW_RECORDS: usize = 2 * crate::steady::MIN_BLOCKS;
/// Smallest `control.sigma_z`, Pa (as the plane-shear cell).
pub const MIN_SIGMA_Z: f64 = 1e-3;
/// Largest `control.sigma_z` as a fraction of `material.youngs_modulus` (Hertz overlaps of
/// ≈ 0.2 d beyond it; as the plane-shear cell).
pub const MAX_SIGMA_Z_OVER_E: f64 = 0.1;
/// Largest servo coefficient f_s of Eq. 3.7 (App. A.4 uses 4.25).
pub const MAX_SERVO_COEFFICIENT: f64 = 1000.0;
/// Most a plate sphere may move in one step, in units of d (a contact is not resolved
/// beyond it): checked for the bottom plate's rim speed ω_z R_o and for the top plate's
/// largest servo speed f_s ω_z R.
pub const MAX_PLATE_STEP_OVER_D: f64 = 0.1;
/// Most radial bins or vertical layers of the profiles.
pub const MAX_BINS: usize = 10_000;
/// Largest `measure.drift.z` (as the plane-shear cell).
pub const MAX_DRIFT_Z: f64 = 10.0;
/// Range of `measure.drift.relative_tolerance` (as the plane-shear cell).
pub const DRIFT_RELATIVE_TOLERANCE_RANGE: (f64, f64) = (1e-9, 1.0);

/// Flowing spheres of App. A.4 (`n_` = 6665, a 4d-thick ring); Sec. 3.3.2 has twice as many,
/// 13,330, in the 8d-thick ring the thesis selects.
pub const APP_A4_PARTICLES: usize = 6665;

/// App. A.4's size classes for d = 0.005 m: generation radius (m, doubled by `ini rad mult 2`)
/// and the count of its id range (`gen hertz id 1 222 rad 0.001015625 …`).
pub const APP_A4_CLASSES: [(f64, usize); 7] = [
    (0.001015625, 222),
    (0.0010625, 556),
    (0.001125, 1444),
    (0.0011875, 1166),
    (0.00125, 1166),
    (0.0013125, 1222),
    (0.00138, 889),
];
/// App. A.4's nominal diameter `d_`, m.
pub const APP_A4_NOMINAL_DIAMETER: f64 = 0.005;

/// The size distribution of the ring shear cell for nominal diameter `diameter` and
/// `particles` spheres: App. A.4's seven classes (diameters 4 × 0.001015625 … 4 × 0.00138 m at
/// d = 5 mm, i.e. 0.8125 d … 1.104 d, Sec. 3.3.2's "4.1 mm to 5.5 mm", count mean 0.974 d;
/// the beads of Fig. 3.3 scaled, the same radii as App. A.1 divided by 8) scaled by
/// d / 0.005 m, with App. A.4's counts scaled to `particles` by largest remainders (exact for
/// 6665 and for Sec. 3.3.2's 13,330). The counts are App. A.4's own, not App. A.1's scaled
/// (those would give 560, 1440, … for 6665).
pub fn app_a4_classes(diameter: f64, particles: usize) -> Vec<SizeClass> {
    let scale = diameter / APP_A4_NOMINAL_DIAMETER;
    let n = particles as f64;
    let exact: Vec<f64> = APP_A4_CLASSES.iter().map(|c| c.1 as f64 * n / APP_A4_PARTICLES as f64).collect();
    let mut counts: Vec<usize> = exact.iter().map(|x| x.floor() as usize).collect();
    let mut order: Vec<usize> = (0..exact.len()).collect();
    order.sort_by(|&a, &b| (exact[b] - exact[b].floor()).total_cmp(&(exact[a] - exact[a].floor())));
    let missing = particles.saturating_sub(counts.iter().sum::<usize>());
    for &k in order.iter().take(missing) {
        counts[k] += 1;
    }
    APP_A4_CLASSES
        .iter()
        .zip(counts)
        .map(|(c, count)| SizeClass { diameter: 4.0 * c.0 * scale, count })
        .filter(|c| c.count > 0)
        .collect()
}

/// Geometry and sphere set.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CellSection {
    /// Nominal particle diameter d, m, in (0, 10]: the plate spheres' diameter and the d of
    /// Eq. 3.8, 3.10 and H_d = H_s − d (App. A.4 `d_` = 0.005 m).
    pub diameter: f64,
    /// Inner cylinder radius R_i, m, ≥ 0; 0 makes the cylindrical shear cell of Sec. 5.3.1
    /// (no inner wall). App. A.4: `rad_avg − t_/2`.
    pub inner_radius: f64,
    /// Outer cylinder radius R_o, m, with R_o − R_i ≥ d (at least one ring of plate spheres)
    /// and R_o ≤ 200 d. App. A.4: `rad_avg + t_/2`.
    pub outer_radius: f64,
    /// Initial height H from the bottom of the bottom plate to the top of the top plate, m, in
    /// [2d + 2 d_max, 1000 d] (App. A.4 `H_` = 12 d); the spheres are generated between z = d
    /// and H − d.
    pub height: f64,
    /// Number of flowing spheres, in [1, 10⁶] (App. A.4 `n_` = 6665; Sec. 3.3.2: 13,330).
    #[serde(default = "default_particles")]
    pub particles: usize,
    /// Seed of the random generation.
    #[serde(default = "one_u64")]
    pub seed: u64,
}

fn default_particles() -> usize {
    APP_A4_PARTICLES
}
fn one_u64() -> u64 {
    1
}

/// Stress control of the top plate (thesis Eq. 3.7).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlSection {
    /// Applied vertical stress σ_Z^a, Pa, in [10⁻³, E/10] (App. A.4 `s_` = 150 kPa).
    pub sigma_z: f64,
    /// Coefficient f_s of Eq. 3.7, dimensionless, in (0, 1000] (App. A.4 `_alpha` = 4.25;
    /// Sec. 3.3.1: chosen so that the steady σ_Z^m is close to σ_Z^a).
    #[serde(default = "default_servo_coefficient")]
    pub servo_coefficient: f64,
}

fn default_servo_coefficient() -> f64 {
    4.25
}

/// The shearing and how long it lasts.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShearSection {
    /// Angular velocity ω_z of the bottom plate about +z, rad/s, finite and non-zero (App. A.4
    /// `Rad_Velo`).
    pub angular_velocity: f64,
    /// Equal increments of the ramp to ω_z (App. A.4 `incr_` = 4), in [1, 10⁶].
    #[serde(default = "four_u32")]
    pub increments: u32,
    /// Steps each increment is held (App. A.4: `cyc 5000`), ≥ 1.
    #[serde(default = "five_thousand")]
    pub increment_steps: u64,
    /// Least time at the full ω_z before the run may end, s, > 0 (Sec. 3.3.2: 2.0 s).
    #[serde(default = "two_f64")]
    pub min_shear_time: f64,
    /// Shortest steady window to average over, s, > 0, at most the longest run (default 1 s).
    #[serde(default = "one_f64")]
    pub min_average_time: f64,
    /// Longest time at the full ω_z, s (default 4 × `min_shear_time`), ≥ `min_shear_time`.
    #[serde(default)]
    pub max_shear_time: Option<f64>,
}

fn four_u32() -> u32 {
    4
}
fn five_thousand() -> u64 {
    5000
}
fn two_f64() -> f64 {
    2.0
}
fn one_f64() -> f64 {
    1.0
}

impl ShearSection {
    /// The longest shearing time, s.
    pub fn max_time(&self) -> f64 {
        self.max_shear_time.unwrap_or(4.0 * self.min_shear_time)
    }
}

/// Set-up and time step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProcedureSection {
    /// Δt as a fraction of the critical step, in (0, 1] (App. A.4 `Safety_fac` 0.35).
    #[serde(default = "default_safety")]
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
    /// Steps per growth stage, ≥ 1 (default 200: 20 × 200 = App. A.4's `Cycle 4000`).
    #[serde(default = "two_hundred")]
    pub growth_steps: u64,
    /// Consolidation steps under σz by the servo, ≥ 0 (default 20,000; App. A.4 solves to an
    /// unbalanced-force ratio of 0.045, at most 500,000 cycles).
    #[serde(default = "twenty_thousand")]
    pub consolidation_steps: u64,
    /// Verlet skin in units of d, > 0 (default 0.1).
    #[serde(default = "tenth")]
    pub skin: f64,
}

fn default_safety() -> f64 {
    0.35
}
fn twenty() -> u32 {
    20
}
fn two_hundred() -> u64 {
    200
}
fn twenty_thousand() -> u64 {
    20_000
}
fn tenth() -> f64 {
    0.1
}

impl Default for ProcedureSection {
    fn default() -> Self {
        Self {
            safety_factor: default_safety(),
            time_step: None,
            allow_large_time_step: false,
            growth_stages: twenty(),
            growth_steps: two_hundred(),
            consolidation_steps: twenty_thousand(),
            skin: tenth(),
        }
    }
}

/// Sampling, profiles and the steady-state test.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeasureSection {
    /// Steps between samples, ≥ 1 (thesis: 10).
    #[serde(default = "ten_u64")]
    pub sample_every: u64,
    /// Samples per record, ≥ 1 (default 16); sample_every × record_samples ≤ 10⁹.
    #[serde(default = "sixteen")]
    pub record_samples: u64,
    /// Radial bins of the profiles across [R_i, R_o], in [1, 10⁴]; omitted: one per ring of
    /// plate spheres (⌊(R_o − R_i)/d⌋).
    #[serde(default)]
    pub radial_bins: Option<usize>,
    /// Layers left out at each end of the vertical profile for the profile shear rate, the
    /// granular temperature, the coordination number and the sliding fraction (default 1, as
    /// the plane-shear cell).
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
            radial_bins: None,
            exclude_layers: 1,
            drift: DriftTest::default(),
        }
    }
}

/// A ring-shear (or cylindrical-shear) experiment: the TOML config of `granflow dem ring-shear`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RingShearConfig {
    /// Geometry and spheres.
    pub cell: CellSection,
    /// Particle and plate material (default thesis Table 3.1).
    #[serde(default = "Material::thesis_table_3_1")]
    pub material: Material,
    /// Contact law (Hertz-Mindlin, Eq. 3.1–3.3).
    #[serde(default)]
    pub contact: ContactSection,
    /// Stress control of the top plate.
    pub control: ControlSection,
    /// Shearing.
    pub shear: ShearSection,
    /// Set-up.
    #[serde(default)]
    pub procedure: ProcedureSection,
    /// Measurements.
    #[serde(default)]
    pub measure: MeasureSection,
    /// A fraction of the flowing spheres replaced by rigid clumps of the same volume (thesis
    /// Sec. 3.3.2, 5.3.1; App. A.4 `clump replace 1 angular_particle frac_cl`); none by default.
    #[serde(default)]
    pub clumps: Option<ClumpReplacement>,
}

impl RingShearConfig {
    /// A ring of mean radius `mean_radius` and thickness `thickness` (m) with App. A.4's
    /// defaults otherwise: initial height 12 d, 6665 spheres of nominal diameter `diameter`,
    /// σz `sigma_z` (Pa), ω_z `angular_velocity` (rad/s), f_s = 4.25, 4 increments of 5000
    /// steps, at least 2 s of shearing.
    pub fn new(diameter: f64, mean_radius: f64, thickness: f64, sigma_z: f64, angular_velocity: f64) -> Self {
        Self {
            cell: CellSection {
                diameter,
                inner_radius: mean_radius - 0.5 * thickness,
                outer_radius: mean_radius + 0.5 * thickness,
                height: 12.0 * diameter,
                particles: APP_A4_PARTICLES,
                seed: 1,
            },
            material: Material::thesis_table_3_1(),
            contact: ContactSection::default(),
            control: ControlSection { sigma_z, servo_coefficient: default_servo_coefficient() },
            shear: ShearSection {
                angular_velocity,
                increments: 4,
                increment_steps: 5000,
                min_shear_time: 2.0,
                min_average_time: 1.0,
                max_shear_time: None,
            },
            procedure: ProcedureSection::default(),
            measure: MeasureSection::default(),
            clumps: None,
        }
    }

    /// Mean radius R = (R_o + R_i)/2 of Eq. 3.7 and 3.10, m.
    pub fn mean_radius(&self) -> f64 {
        0.5 * (self.cell.inner_radius + self.cell.outer_radius)
    }

    /// Rings of plate spheres, ⌊(R_o − R_i)/d⌋ (App. A.4 `nr_` = t/d).
    pub fn rings(&self) -> usize {
        ((self.cell.outer_radius - self.cell.inner_radius) / self.cell.diameter + 1e-9).floor() as usize
    }

    /// Radial bins of the profiles.
    pub fn radial_bins(&self) -> usize {
        self.measure.radial_bins.unwrap_or_else(|| self.rings().max(1))
    }

    /// The flowing spheres' size classes: the distribution of thesis Fig. 3.3 (the polystyrene
    /// beads of Savage & Sayed 1984) as App. A.4 lists it ([`app_a4_classes`]).
    pub fn size_classes(&self) -> Vec<SizeClass> {
        app_a4_classes(self.cell.diameter, self.cell.particles)
    }

    /// Checks every field against its range (errors name the field and the range).
    pub fn validate(&self) -> Result<(), DemError> {
        if let Some(k) = &self.clumps {
            k.validate("clumps")?;
        }
        let c = &self.cell;
        check_range("cell.diameter", c.diameter, 0.0, 10.0, true, false).map_err(|e| note(e, "m"))?;
        let d = c.diameter;
        check_range("cell.outer_radius", c.outer_radius, d, MAX_OUTER_RADIUS_OVER_D * d, false, false)
            .map_err(|e| note(e, "m (at least d, at most 200 d)"))?;
        check_range("cell.inner_radius", c.inner_radius, 0.0, c.outer_radius - d, false, false)
            .map_err(|e| note(e, "m (0 for the cylindrical cell; at most cell.outer_radius − d)"))?;
        let dmax = DMAX_OVER_D * d;
        check_range("cell.height", c.height, 2.0 * d + 2.0 * dmax, MAX_HEIGHT_OVER_D * d, false, false)
            .map_err(|e| note(e, "m (at least 2 d + 2 d_max, at most 1000 d)"))?;
        if c.particles == 0 || c.particles > MAX_PARTICLES {
            return Err(DemError::OutOfRange {
                field: "cell.particles".into(),
                value: c.particles as f64,
                expected: format!("[1, {MAX_PARTICLES}] flowing spheres"),
            });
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
        check_range(
            "control.servo_coefficient",
            self.control.servo_coefficient,
            0.0,
            MAX_SERVO_COEFFICIENT,
            true,
            false,
        )?;
        let s = &self.shear;
        if !s.angular_velocity.is_finite() || s.angular_velocity == 0.0 {
            return Err(DemError::OutOfRange {
                field: "shear.angular_velocity".into(),
                value: s.angular_velocity,
                expected: "a finite non-zero angular velocity (rad/s)".into(),
            });
        }
        if s.increments == 0 || s.increments > 1_000_000 {
            return Err(DemError::OutOfRange {
                field: "shear.increments".into(),
                value: s.increments as f64,
                expected: "[1, 1000000]".into(),
            });
        }
        if s.increment_steps == 0 {
            return Err(DemError::OutOfRange {
                field: "shear.increment_steps".into(),
                value: 0.0,
                expected: "≥ 1 steps".into(),
            });
        }
        check_range("shear.min_shear_time", s.min_shear_time, 0.0, 1e6, true, false)
            .map_err(|e| note(e, "s"))?;
        if let Some(m) = s.max_shear_time {
            check_range("shear.max_shear_time", m, s.min_shear_time, 1e6, false, false)
                .map_err(|e| note(e, "s (at least shear.min_shear_time)"))?;
        }
        check_range("shear.min_average_time", s.min_average_time, 0.0, s.max_time(), true, false)
            .map_err(|e| note(e, "s (at most shear.max_shear_time, default 4 × shear.min_shear_time)"))?;
        let p = &self.procedure;
        check_range("procedure.safety_factor", p.safety_factor, 0.0, 1.0, true, false)?;
        if let Some(dt) = p.time_step {
            check_range("procedure.time_step", dt, 0.0, 1.0, true, false).map_err(|e| note(e, "s"))?;
        }
        if p.growth_stages == 0 || p.growth_stages > 1_000_000 {
            return Err(DemError::OutOfRange {
                field: "procedure.growth_stages".into(),
                value: p.growth_stages as f64,
                expected: "[1, 1000000]".into(),
            });
        }
        if p.growth_steps == 0 {
            return Err(DemError::OutOfRange {
                field: "procedure.growth_steps".into(),
                value: 0.0,
                expected: "≥ 1 steps".into(),
            });
        }
        check_range("procedure.skin", p.skin, 0.0, 10.0, true, false).map_err(|e| note(e, "(units of d)"))?;
        let set_up = u64::from(p.growth_stages)
            .saturating_mul(p.growth_steps)
            .saturating_add(p.consolidation_steps)
            .saturating_add(u64::from(s.increments).saturating_mul(s.increment_steps));
        if set_up > MAX_STEPS {
            return Err(DemError::InvalidSetup(format!(
                "procedure.growth_stages × procedure.growth_steps + procedure.consolidation_steps + \
                 shear.increments × shear.increment_steps = {set_up} steps before the measured shearing, \
                 more than the {MAX_STEPS} one run may take"
            )));
        }
        let m = &self.measure;
        if m.sample_every == 0
            || m.record_samples == 0
            || m.sample_every.saturating_mul(m.record_samples) > 1_000_000_000
        {
            return Err(DemError::InvalidSetup(format!(
                "measure.sample_every = {} and measure.record_samples = {} must be ≥ 1 with a product of at most 10⁹ steps per record",
                m.sample_every, m.record_samples
            )));
        }
        if let Some(n) = m.radial_bins
            && (n == 0 || n > MAX_BINS)
        {
            return Err(DemError::OutOfRange {
                field: "measure.radial_bins".into(),
                value: n as f64,
                expected: format!("[1, {MAX_BINS}]"),
            });
        }
        if m.exclude_layers > MAX_BINS {
            return Err(DemError::OutOfRange {
                field: "measure.exclude_layers".into(),
                value: m.exclude_layers as f64,
                expected: format!("[0, {MAX_BINS}]"),
            });
        }
        check_range("measure.drift.z", m.drift.z, 0.0, MAX_DRIFT_Z, true, false)?;
        let (rlo, rhi) = DRIFT_RELATIVE_TOLERANCE_RANGE;
        check_range("measure.drift.relative_tolerance", m.drift.relative_tolerance, rlo, rhi, false, false)?;
        Ok(())
    }
}
