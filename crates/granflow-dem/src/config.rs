//! The config of a DEM box (`granflow dem run CONFIG.toml`, the Python package): domain,
//! materials, contact law, walls, initial particles, run length and output cadence. Every key
//! with its unit and range is listed in docs/dem.md.

use std::path::PathBuf;

use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::clump::ClumpReplacement;
use crate::contact::hertz::check_calibrated_restitution;
use crate::contact::{ContactModel, HertzDamping};
use crate::domain::Domain;
use crate::error::{DemError, check_range};
use crate::group::Motion;
use crate::insertion::{SizeClass, random_packing};
use crate::io::lammps_data::DataFile;
use crate::material::{MAX_FRICTION, Material};
use crate::particles::ParticleSpec;
use crate::problems;
use crate::sim::{SimConfig, Simulation};
use crate::wall::{CylinderWall, PlaneWall};

/// The whole config file.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    /// The box.
    pub domain: Domain,
    /// Gravity, m/s².
    #[serde(default)]
    pub gravity: [f64; 3],
    /// Verlet skin, m (default 0.1 × the largest diameter).
    #[serde(default)]
    pub skin: Option<f64>,
    /// Re-sort the particle columns every this many neighbour rebuilds (0 = never).
    #[serde(default = "default_sort")]
    pub sort_interval: u32,
    /// Species 0, 1, … (`[[materials]]`).
    pub materials: Vec<Material>,
    /// Contact law (`[contact] law = "hertz-mindlin" | "hooke"`).
    #[serde(default)]
    pub contact: ContactModel,
    /// Plane walls (`[[walls]]`).
    #[serde(default)]
    pub walls: Vec<PlaneWall>,
    /// Cylindrical walls (`[[cylinders]]`), numbered after the plane walls.
    #[serde(default)]
    pub cylinders: Vec<CylinderWall>,
    /// Initial particles.
    pub particles: ParticleSource,
    /// A fraction of the initial (non-fixed) spheres replaced by rigid clumps of the same
    /// volume (`[clumps]`; none by default).
    #[serde(default)]
    pub clumps: Option<ClumpReplacement>,
    /// Run length and time step.
    pub run: RunSection,
    /// Output cadence.
    #[serde(default)]
    pub output: OutputSection,
}

fn default_sort() -> u32 {
    20
}

/// Where the initial particles come from.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(tag = "source", rename_all = "kebab-case", deny_unknown_fields)]
pub enum ParticleSource {
    /// Random non-overlapping polydisperse insertion.
    Random {
        /// Seed of the insertion (and of the initial velocities).
        seed: u64,
        /// Size classes `[{ diameter = …, count = … }]` (m).
        #[serde(default)]
        classes: Vec<SizeClass>,
        /// Instead of `classes`: the 750 spheres of thesis App. A.1 scaled to this mean diameter (m).
        #[serde(default)]
        app_a1_mean_diameter: Option<f64>,
        /// Insertion region (default: the domain).
        #[serde(default)]
        region_lo: Option<[f64; 3]>,
        /// Insertion region upper corner.
        #[serde(default)]
        region_hi: Option<[f64; 3]>,
        /// Minimum surface gap between inserted spheres, m.
        #[serde(default)]
        gap: f64,
        /// Trials per sphere before giving up.
        #[serde(default = "default_attempts")]
        max_attempts: usize,
        /// Initial velocity components uniform in ±this, m/s.
        #[serde(default)]
        velocity_scale: f64,
        /// Species of the inserted spheres.
        #[serde(default)]
        species: u16,
    },
    /// A LAMMPS `atom_style sphere` data file (gzip accepted).
    Data {
        /// Path, relative to the config file's folder.
        path: PathBuf,
        /// Factor applied to lengths (positions, diameters, box is taken from `[domain]`).
        #[serde(default = "one")]
        length_scale: f64,
        /// Factor applied to velocities.
        #[serde(default = "one")]
        velocity_scale: f64,
        /// Factor applied to angular velocities.
        #[serde(default = "one")]
        spin_scale: f64,
        /// Use the file's densities (times `density_scale`) instead of the material's.
        #[serde(default)]
        use_file_density: bool,
        /// Factor applied to the file's densities.
        #[serde(default = "one")]
        density_scale: f64,
        /// Atom types held fixed (a prescribed group at rest), e.g. `[2]` for the chute base.
        #[serde(default)]
        fixed_types: Vec<u32>,
    },
}

fn default_attempts() -> usize {
    1_000_000
}

fn one() -> f64 {
    1.0
}

/// Run length and time step.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RunSection {
    /// Steps to run (total, counted from step 0).
    #[serde(default)]
    pub steps: Option<u64>,
    /// Or: simulated time to reach, s.
    #[serde(default)]
    pub duration: Option<f64>,
    /// Explicit time step, s.
    #[serde(default)]
    pub time_step: Option<f64>,
    /// Or: fraction of the critical step (default 0.25, thesis App. A.1).
    #[serde(default)]
    pub safety_factor: Option<f64>,
    /// Accept an explicit `time_step` above the critical one (default false: refused, since
    /// the contacts are then not resolved and the run blows up).
    #[serde(default)]
    pub allow_large_time_step: bool,
    /// Worker threads (0 = all cores).
    #[serde(default)]
    pub threads: usize,
}

/// Output cadence in steps (0 = never).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    /// Thermo row every this many steps.
    #[serde(default = "default_thermo")]
    pub thermo_every: u64,
    /// VTK snapshot every this many steps.
    #[serde(default)]
    pub vtk_every: u64,
    /// LAMMPS-style particle dump every this many steps.
    #[serde(default)]
    pub dump_every: u64,
    /// Contact-force dump every this many steps.
    #[serde(default)]
    pub contacts_every: u64,
    /// Checkpoint every this many steps (one is always written at the end).
    #[serde(default)]
    pub checkpoint_every: u64,
}

fn default_thermo() -> u64 {
    100
}

impl Default for OutputSection {
    fn default() -> Self {
        Self { thermo_every: 100, vtk_every: 0, dump_every: 0, contacts_every: 0, checkpoint_every: 0 }
    }
}

/// Most steps one run may take (a time step of 10⁻³⁰ s with a duration of 1 s would otherwise
/// loop for ever).
pub const MAX_RUN_STEPS: u64 = 10_000_000_000;

impl RunConfig {
    /// The checks that need no particle: the domain, the contact law's own ranges, the
    /// calibrated damping's restitution floor, the walls' friction and position.
    fn validate_static(&self) -> Result<(), DemError> {
        let cfg = self;
        cfg.domain.validate()?;
        if let Some(c) = &cfg.clumps {
            c.validate("clumps")?;
        }
        match &cfg.contact {
            ContactModel::Hooke(p) => p.validate()?,
            ContactModel::HertzMindlin { damping: HertzDamping::Calibrated, .. } => {
                for (k, m) in cfg.materials.iter().enumerate() {
                    check_calibrated_restitution(&format!("materials[{k}].restitution"), m.restitution)?;
                }
            }
            ContactModel::HertzMindlin { .. } => {}
        }
        for (i, w) in cfg.walls.iter().enumerate() {
            check_range(&format!("walls[{i}].friction"), w.friction, 0.0, MAX_FRICTION, false, false)?;
            let n = w.normal;
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            if !(len.is_finite() && len > 0.0) {
                return Err(DemError::InvalidSetup(format!(
                    "walls[{i}].normal = {n:?} must be a non-zero finite vector"
                )));
            }
            // Every component bounded like a domain corner: a point at 1e308 in the wall's
            // plane means nothing and ruins the distances n·(x − p) in double precision.
            for (k, &x) in w.point.iter().enumerate() {
                check_range(
                    &format!("walls[{i}].point[{k}]"),
                    x,
                    -crate::domain::MAX_COORDINATE,
                    crate::domain::MAX_COORDINATE,
                    false,
                    false,
                )?;
            }
            let u = n.map(|x| x / len);
            let (a, b) = cfg.domain.extent_along(u);
            let margin = b - a;
            let off = u[0] * w.point[0] + u[1] * w.point[1] + u[2] * w.point[2];
            if !(off.is_finite() && off >= a - margin && off <= b + margin) {
                return Err(DemError::OutOfRange {
                    field: format!("walls[{i}].point"),
                    value: off,
                    expected: format!(
                        "the point's position along the wall's normal must lie within the domain's \
                         extent along it, widened by that extent on each side: [{}, {}] m",
                        a - margin,
                        b + margin
                    ),
                });
            }
        }
        for (i, c) in cfg.cylinders.iter().enumerate() {
            check_range(&format!("cylinders[{i}].friction"), c.friction, 0.0, MAX_FRICTION, false, false)?;
        }
        Ok(())
    }

    /// Builds the simulation this config describes. `data` is the parsed data file of
    /// `particles.source = "data"` (the caller reads `particles.path`; the engine does no file I/O
    /// here), ignored for random insertion.
    pub fn build(&self, data: Option<&DataFile>) -> Result<Simulation, DemError> {
        let cfg = self;
        if cfg.materials.is_empty() {
            return Err(DemError::InvalidSetup(
                "materials: at least one [[materials]] entry is required".into(),
            ));
        }
        // Named as in the config (the engine's own checks say `species[k]`).
        for (k, m) in cfg.materials.iter().enumerate() {
            m.validate(&format!("materials[{k}]"))?;
        }
        // Everything that needs no particle is checked before any is inserted or read.
        cfg.validate_static()?;
        // Particles first (the skin default needs the largest diameter).
        let mut specs: Vec<ParticleSpec> = Vec::new();
        let mut fixed: Vec<bool> = Vec::new();
        match &cfg.particles {
            ParticleSource::Random {
                seed,
                classes,
                app_a1_mean_diameter,
                region_lo,
                region_hi,
                gap,
                max_attempts,
                velocity_scale,
                species,
            } => {
                let classes = match (app_a1_mean_diameter, classes.is_empty()) {
                    (Some(d), true) => problems::app_a1_size_classes(*d),
                    (None, false) => classes.clone(),
                    _ => {
                        return Err(DemError::InvalidSetup(
                            "particles: give exactly one of `classes` and `app_a1_mean_diameter`".into(),
                        ));
                    }
                };
                let lo = region_lo.unwrap_or(cfg.domain.lo);
                let hi = region_hi.unwrap_or(cfg.domain.hi);
                let placed = random_packing(&cfg.domain, lo, hi, &classes, *gap, *seed, *max_attempts)?;
                let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed.wrapping_add(1));
                for p in placed {
                    let mut s = ParticleSpec::new(p.position, p.radius);
                    s.species = *species;
                    if *velocity_scale != 0.0 {
                        s.velocity = [0, 1, 2].map(|_| velocity_scale * (2.0 * rng.random::<f64>() - 1.0));
                    }
                    specs.push(s);
                    fixed.push(false);
                }
            }
            ParticleSource::Data {
                path,
                length_scale,
                velocity_scale,
                spin_scale,
                use_file_density,
                density_scale,
                fixed_types,
            } => {
                let data = data.ok_or_else(|| {
                    DemError::InvalidSetup(format!(
                        "particles.path: the data file {} was not read",
                        path.display()
                    ))
                })?;
                for &t in fixed_types {
                    if t == 0 || t > data.atom_types {
                        return Err(DemError::OutOfRange {
                            field: "particles.fixed_types".into(),
                            value: t as f64,
                            expected: format!("an atom type of the data file, [1, {}]", data.atom_types),
                        });
                    }
                }
                for a in &data.atoms {
                    if a.atom_type == 0 || a.atom_type > data.atom_types {
                        return Err(DemError::InvalidSetup(format!(
                            "particles.path: atom {} has type {}, but the file declares {} atom types",
                            a.id, a.atom_type, data.atom_types
                        )));
                    }
                    for k in 0..3 {
                        let x = a.position[k] * length_scale;
                        let inside = (cfg.domain.lo[k]..=cfg.domain.hi[k]).contains(&x);
                        if !cfg.domain.periodic[k] && !inside {
                            return Err(DemError::InvalidSetup(format!(
                                "particles.path: atom {} lies outside the domain along axis {k} ({x} m, \
                                 domain [{}, {}] m, not periodic)",
                                a.id, cfg.domain.lo[k], cfg.domain.hi[k]
                            )));
                        }
                    }
                    let mut s = ParticleSpec::new(
                        a.position.map(|x| x * length_scale),
                        0.5 * a.diameter * length_scale,
                    );
                    s.id = Some(a.id);
                    s.velocity = a.velocity.map(|v| v * velocity_scale);
                    s.spin = a.spin.map(|w| w * spin_scale);
                    if *use_file_density {
                        s.density = Some(a.density * density_scale);
                    }
                    let is_fixed = fixed_types.contains(&a.atom_type);
                    if is_fixed {
                        s.velocity = [0.0; 3];
                        s.spin = [0.0; 3];
                    }
                    specs.push(s);
                    fixed.push(is_fixed);
                }
            }
        }
        if specs.is_empty() {
            return Err(DemError::InvalidSetup(
                "particles: the config gives no particles (every class has count 0?)".into(),
            ));
        }
        if let ContactModel::Hooke(p) = &cfg.contact {
            // The lightest sphere (its species' density, or the file's), checked before the
            // engine is built.
            let m_min = specs
                .iter()
                .map(|s| {
                    let rho = s.density.unwrap_or_else(|| {
                        cfg.materials.get(s.species as usize).map_or(f64::NAN, |m| m.density)
                    });
                    rho * 4.0 / 3.0 * std::f64::consts::PI * s.radius.powi(3)
                })
                .filter(|m| m.is_finite() && *m > 0.0)
                .fold(f64::INFINITY, f64::min);
            if m_min.is_finite() {
                p.validate_damping(m_min)?;
            }
        }
        let dmax = specs.iter().map(|s| 2.0 * s.radius).fold(0.0, f64::max);
        let skin = cfg.skin.unwrap_or(0.1 * dmax);
        let sim_cfg = SimConfig {
            domain: cfg.domain,
            species: cfg.materials.clone(),
            contact: cfg.contact,
            gravity: cfg.gravity,
            skin,
            sort_interval: cfg.sort_interval,
        };
        let mut sim = Simulation::new(sim_cfg)?;
        for w in &cfg.walls {
            sim.add_wall(*w)?;
        }
        for c in &cfg.cylinders {
            sim.add_wall(*c)?;
        }
        let fixed_group = if fixed.iter().any(|&f| f) {
            Some(sim.add_group("fixed", Motion::Prescribed, [0.0; 3]))
        } else {
            None
        };
        let (shape, mut plan) = match &cfg.clumps {
            Some(c) => (Some(c.shape("clumps")?), c.plan(fixed.iter().filter(|&&f| !f).count()).into_iter()),
            None => (None, Vec::new().into_iter()),
        };
        for (mut s, f) in specs.into_iter().zip(fixed) {
            if f {
                s.group = fixed_group.expect("fixed group exists");
                sim.add_particle(s)?;
                continue;
            }
            let clump = plan.next().flatten().map(|q| (shape.as_ref().expect("a shape with a plan"), q));
            if clump.is_some() {
                // A clump takes the next free ids (its members'), not a data file's atom id.
                s.id = None;
            }
            sim.add_sphere_or_clump(s, clump)?;
        }
        match (cfg.run.time_step, cfg.run.safety_factor) {
            (Some(dt), None) => sim.set_explicit_time_step(
                dt,
                cfg.run.allow_large_time_step,
                "run.time_step",
                "run.safety_factor",
            )?,
            (None, sf) => {
                sim.set_time_step_from_safety_factor(sf.unwrap_or(0.25))?;
            }
            (Some(_), Some(_)) => {
                return Err(DemError::InvalidSetup(
                    "run: give at most one of `time_step` and `safety_factor`".into(),
                ));
            }
        }
        Ok(sim)
    }
}
