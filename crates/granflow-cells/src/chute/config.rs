//! The inclined-chute config (`granflow dem chute CONFIG.toml`), thesis Sec. 3.4 and App. A.2.

use serde::{Deserialize, Serialize};

use granflow_dem::contact::ContactModel;
use granflow_dem::error::{DemError, check_range};
use granflow_dem::insertion::SizeClass;
use granflow_dem::material::Material;

use crate::plane_shear::app_a1_classes;
use crate::steady::DriftTest;

/// Largest box side (length, width) in units of d.
pub const MAX_SIDE_OVER_D: f64 = 1000.0;
/// Largest box height in units of d (App. A.2 uses 50 d).
pub const MAX_HEIGHT_OVER_D: f64 = 1e4;
/// Most flowing spheres of one chute.
pub const MAX_PARTICLES: usize = 10_000_000;
/// Most steps of one chute run (all phases).
pub const MAX_STEPS: u64 = 10_000_000_000;
/// Fewest records the shortest averaging window must hold (the drift test compares two halves
/// of at least [`crate::steady::MIN_BLOCKS`] records each).
pub const MIN_WINDOW_RECORDS: usize = 2 * crate::steady::MIN_BLOCKS;

/// The whole config.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChuteConfig {
    /// Box and particles.
    pub cell: ChuteCell,
    /// The fixed base.
    #[serde(default)]
    pub base: BaseSection,
    /// Inclination and gravity.
    pub flow: FlowSection,
    /// Particle material (thesis Table 3.1 by default).
    #[serde(default = "Material::thesis_table_3_1")]
    pub material: Material,
    /// Contact law (`law = "hertz-mindlin"` with `damping`, `mixing`, or `law = "hooke"` with
    /// LAMMPS `gran/hooke/history` parameters); default Hertz-Mindlin, PFC damping.
    #[serde(default)]
    pub contact: ContactModel,
    /// Set-up and time step.
    #[serde(default)]
    pub procedure: ChuteProcedure,
    /// Sampling and the steady-state test.
    #[serde(default)]
    pub measure: ChuteMeasure,
}

/// Box and particles (App. A.2: 7 d long, 4 d wide, 50 d high, 825 spheres of d = 0.04 m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChuteCell {
    /// Mean particle diameter d, m, in (0, 10].
    pub diameter: f64,
    /// Box length along the flow (x, periodic), in d; default 7.
    #[serde(default = "seven")]
    pub length: f64,
    /// Box width (y, periodic), in d; default 4.
    #[serde(default = "four")]
    pub width: f64,
    /// Box height (z, a frictionless lid at the top), in d; default 50.
    #[serde(default = "fifty")]
    pub height: f64,
    /// Flowing spheres, with the size distribution of App. A.1/A.2 (0.81–1.10 d) unless
    /// `monodisperse`.
    pub particles: usize,
    /// All flowing spheres of diameter d (Silbert et al. 2001) instead of App. A.1's spread.
    #[serde(default)]
    pub monodisperse: bool,
    /// Random seed of the generation (and of a bumpy base).
    #[serde(default = "one")]
    pub seed: u64,
}

fn seven() -> f64 {
    7.0
}
fn four() -> f64 {
    4.0
}
fn fifty() -> f64 {
    50.0
}
fn one() -> u64 {
    1
}

/// Kind of fixed base.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BaseKind {
    /// Spheres of diameter d in a square array, touching (App. A.2 `rough_surfacebottom`; the
    /// "flat-frictional" base of thesis Tables 6.5–6.6).
    #[default]
    Flat,
    /// A random monolayer of fixed spheres of radius r_b = `base.diameter`·d/2, placed by random
    /// sequential addition to near jamming coverage in the plane, with centres at random heights
    /// r_b + [0, `base.roughness`·d] (a bumpy base in the manner of Silbert et al. 2001).
    Bumpy,
    /// A slice `base.thickness`·d thick cut from the middle of a random packing of spheres of
    /// radius r_b settled under gravity in the cell's periodic rectangle (the base of Silbert
    /// et al. 2001, "a rough base made from a slice of a random packing"): every sphere whose
    /// centre lies in the slice is fixed.
    Packing,
}

/// The fixed base.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BaseSection {
    /// `flat`, `bumpy` or `packing`.
    #[serde(default)]
    pub kind: BaseKind,
    /// Diameter of the base spheres, in d, in [0.5, 2]; default 1.
    #[serde(default = "one_f")]
    pub diameter: f64,
    /// Bumpy base: spread of the centre heights, in d, in [0, 1]; default 0.5.
    #[serde(default = "half")]
    pub roughness: f64,
    /// Packing base: thickness of the slice (the spread of its centre heights), in d, in
    /// [1, 5]; default 2.
    #[serde(default = "two")]
    pub thickness: f64,
}

fn one_f() -> f64 {
    1.0
}
fn half() -> f64 {
    0.5
}

impl Default for BaseSection {
    fn default() -> Self {
        Self { kind: BaseKind::Flat, diameter: 1.0, roughness: 0.5, thickness: 2.0 }
    }
}

/// Inclination: gravity (g sin θ, 0, −g cos θ) on an untilted box (thesis Sec. 3.4.1).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlowSection {
    /// Inclination θ, degrees, in (0, 60).
    pub angle_deg: f64,
    /// g, m/s², in [1e-3, 1e3]; default 9.81.
    #[serde(default = "default_gravity")]
    pub gravity: f64,
}

fn default_gravity() -> f64 {
    9.81
}

/// Set-up and time step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChuteProcedure {
    /// Fraction of the critical time step (App. A.2: 0.35), in (0, 1].
    #[serde(default = "default_safety")]
    pub safety_factor: f64,
    /// Explicit time step Δt, s (instead of `safety_factor`).
    #[serde(default)]
    pub time_step: Option<f64>,
    /// Accept an explicit Δt above the critical step.
    #[serde(default)]
    pub allow_large_time_step: bool,
    /// Growth stages from half to full size (App. A.2 `ini rad mult 2`), ≥ 1; default 10.
    #[serde(default = "ten_u32")]
    pub growth_stages: u32,
    /// Steps per growth stage, ≥ 1; default 500.
    #[serde(default = "five_hundred")]
    pub growth_steps: u64,
    /// Settling under vertical gravity (the thesis's consolidation inside vertical walls), s, > 0;
    /// default 0.5.
    #[serde(default = "half")]
    pub settle_time: f64,
    /// Verlet skin, in d; default 0.1.
    #[serde(default = "tenth")]
    pub skin: f64,
}

fn default_safety() -> f64 {
    0.35
}
fn ten_u32() -> u32 {
    10
}
fn five_hundred() -> u64 {
    500
}
fn tenth() -> f64 {
    0.1
}

impl Default for ChuteProcedure {
    fn default() -> Self {
        Self {
            safety_factor: default_safety(),
            time_step: None,
            allow_large_time_step: false,
            growth_stages: 10,
            growth_steps: 500,
            settle_time: 0.5,
            skin: 0.1,
        }
    }
}

/// Sampling (Sec. 3.4.3: every 10 steps) and the steady-state test.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChuteMeasure {
    /// Steps between samples, ≥ 1; default 10 (Sec. 3.4.3).
    #[serde(default = "ten_u64")]
    pub sample_every: u64,
    /// Samples per record, ≥ 1; default 200.
    #[serde(default = "two_hundred")]
    pub record_samples: u64,
    /// Flowing time before the steady-state test starts, s, > 0; default 2.
    #[serde(default = "two")]
    pub min_flow_time: f64,
    /// Shortest averaging window, s, > 0; default 1.
    #[serde(default = "one_f")]
    pub min_average_time: f64,
    /// Longest flowing time, s (default 5 × `min_flow_time`): the run then stops and reports
    /// the trend instead of a steady state.
    #[serde(default)]
    pub max_flow_time: Option<f64>,
    /// A flow whose mean velocity falls below this fraction of √(g d) has stopped; default 1e-3.
    #[serde(default = "stop_fraction")]
    pub stopped_velocity: f64,
    /// The steady-state test on the mean velocity and the kinetic energy per mass.
    #[serde(default)]
    pub drift: DriftTest,
}

fn ten_u64() -> u64 {
    10
}
fn two_hundred() -> u64 {
    200
}
fn two() -> f64 {
    2.0
}
fn stop_fraction() -> f64 {
    1e-3
}

impl Default for ChuteMeasure {
    fn default() -> Self {
        Self {
            sample_every: 10,
            record_samples: 200,
            min_flow_time: 2.0,
            min_average_time: 1.0,
            max_flow_time: None,
            stopped_velocity: 1e-3,
            drift: DriftTest::default(),
        }
    }
}

impl ChuteConfig {
    /// The longest flowing time, s.
    pub fn max_flow_time(&self) -> f64 {
        self.measure.max_flow_time.unwrap_or(5.0 * self.measure.min_flow_time)
    }

    /// The flowing spheres' size classes.
    pub fn size_classes(&self) -> Vec<SizeClass> {
        if self.cell.monodisperse {
            vec![SizeClass { diameter: self.cell.diameter, count: self.cell.particles }]
        } else {
            app_a1_classes(self.cell.diameter, self.cell.particles)
        }
    }

    /// Checks every key (names the key and its range); nothing is allocated before.
    pub fn validate(&self) -> Result<(), DemError> {
        let c = &self.cell;
        check_range("cell.diameter", c.diameter, 0.0, 10.0, true, false)?;
        check_range("cell.length", c.length, 2.0, MAX_SIDE_OVER_D, false, false)?;
        check_range("cell.width", c.width, 2.0, MAX_SIDE_OVER_D, false, false)?;
        check_range("cell.height", c.height, 4.0, MAX_HEIGHT_OVER_D, false, false)?;
        if c.particles == 0 || c.particles > MAX_PARTICLES {
            return Err(DemError::OutOfRange {
                field: "cell.particles".into(),
                value: c.particles as f64,
                expected: format!("[1, {MAX_PARTICLES}]"),
            });
        }
        self.material.validate("material")?;
        if let ContactModel::Hooke(h) = &self.contact {
            h.validate()?;
        }
        let b = &self.base;
        check_range("base.diameter", b.diameter, 0.5, 2.0, false, false)?;
        check_range("base.roughness", b.roughness, 0.0, 1.0, false, false)?;
        check_range("base.thickness", b.thickness, 1.0, 5.0, false, false)?;
        let f = &self.flow;
        check_range("flow.angle_deg", f.angle_deg, 0.0, 60.0, true, true)?;
        check_range("flow.gravity", f.gravity, 1e-3, 1e3, false, false)?;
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
        check_range("procedure.settle_time", p.settle_time, 0.0, 1e4, true, false)?;
        check_range("procedure.skin", p.skin, 0.0, 1.0, true, false)?;
        let m = &self.measure;
        if m.sample_every == 0 || m.record_samples == 0 {
            return Err(DemError::InvalidSetup(
                "measure.sample_every and measure.record_samples must be ≥ 1".into(),
            ));
        }
        if m.sample_every.saturating_mul(m.record_samples) > 1_000_000_000 {
            return Err(DemError::InvalidSetup(
                "measure.sample_every × measure.record_samples is more than 10⁹ steps per record".into(),
            ));
        }
        check_range("measure.min_flow_time", m.min_flow_time, 0.0, 1e5, true, false)?;
        check_range("measure.max_flow_time", self.max_flow_time(), m.min_flow_time, 1e5, false, false)?;
        check_range("measure.min_average_time", m.min_average_time, 0.0, self.max_flow_time(), true, false)?;
        check_range("measure.stopped_velocity", m.stopped_velocity, 0.0, 1.0, false, false)?;
        check_range("measure.drift.z", m.drift.z, 0.0, 10.0, true, false)?;
        check_range("measure.drift.relative_tolerance", m.drift.relative_tolerance, 1e-9, 1.0, false, false)?;
        Ok(())
    }
}
