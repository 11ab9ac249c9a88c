//! The inclined chute of thesis Sec. 3.4 (App. A.2, A.3): spheres flowing down a fixed rough
//! base in a box periodic along and across the flow, under gravity (g sin θ, 0, −g cos θ)
//! instead of a tilted base (Sec. 3.4.1).
//!
//! # Procedure
//! 1. **Growth** (App. A.2 `ini rad mult 2`): the flowing spheres are generated at random at
//!    half size in the box above the base and grown to full size in `growth_stages` stages,
//!    under vertical gravity.
//! 2. **Settling** (`procedure.settle_time`) under vertical gravity. The thesis consolidates
//!    inside frictionless vertical walls under the inclined gravity and then replaces the walls
//!    by periodic boundaries; here the box is periodic from the start and gravity is vertical
//!    until the flow starts, which gives the same settled packing at rest without walls.
//! 3. **Flowing**: gravity tilted; records of `measure.record_samples` samples every
//!    `measure.sample_every` steps (Sec. 3.4.3: every 10 steps). After `measure.min_flow_time`
//!    the run ends when the last L records (L covering `measure.min_average_time`, at least 16)
//!    pass the drift test on the mean velocity and the kinetic energy per mass
//!    ([`crate::steady::DriftTest`]) and so do the last 2L together (a slow approach can look
//!    flat within one window); the 2L records are averaged. A flow that has stopped (mean
//!    velocity below `measure.stopped_velocity` √(g d) after `measure.min_flow_time`) ends then;
//!    at `measure.max_flow_time` without a steady window the run ends and the summary reports
//!    the trend.
//!
//! # Measurements (Sec. 3.4.3)
//! Layers of thickness d_max from the top of the base (the highest base sphere's top), fixed
//! when the flow starts and reaching 3 d above the settled surface; in each, solid fraction by
//! Eq. 3.11 with exact sphere slices, mean velocity and the fluctuations of Eq. 3.6 (each sphere
//! weighted by its mass share in the layer), with block-averaged standard errors over the
//! records of the steady window. The granular temperature T = (⟨u′²_x⟩ + ⟨u²_y⟩ + ⟨u²_z⟩)/3 is
//! reported twice: about the layer's time-averaged mean velocity (Eq. 3.6, as the thesis does)
//! and about each sample's own layer mean (`temperature_own_mean`); in a narrow periodic cell
//! the first also counts slow collective oscillations of the whole column, and the difference
//! is their size. The flow depth H is the solids volume per unit area divided by the bulk solid
//! fraction (the mean over the layers between 0.2 H and 0.8 H, found by fixed-point iteration),
//! the profiles are also given in the dimensionless form of Eq. 6.22j: Z = z/H,
//! û = u/√(g H sin θ), T̂ = T/(g d cos θ).

mod config;

use serde::{Deserialize, Serialize};

pub use config::*;

pub use crate::driver::{Phase, Progress};
use crate::measure::{LayerSums, Layers};
use crate::steady::{Estimate, block_average};
use granflow_dem::checkpoint;
use granflow_dem::domain::Domain;
use granflow_dem::error::DemError;
use granflow_dem::group::Motion;
use granflow_dem::insertion::{SizeClass, random_packing};
use granflow_dem::particles::ParticleSpec;
use granflow_dem::sim::{SimConfig, Simulation};

/// One record: means over its samples.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ChuteRecord {
    /// Engine time of the last sample, s.
    pub time: f64,
    /// Time since the flow started, s (records are taken while flowing only).
    pub flow_time: f64,
    /// Phase (always `flowing`; kept for the time-series columns every cell shares).
    pub phase: Phase,
    /// Mass-weighted mean x-velocity of the flowing spheres, m/s.
    pub mean_velocity: f64,
    /// Translational kinetic energy per mass of the flowing spheres, ½⟨u²⟩, J/kg.
    pub kinetic_energy: f64,
    /// Contact ends on flowing spheres per flowing sphere, at the record's last sample.
    pub coordination_number: f64,
    /// Layer sums of the record (flowing phase only).
    pub layers: Vec<LayerSums>,
    /// Per layer: Σ over samples of Σ m (u − ū_sample)² (all three components, ū_sample the
    /// layer's mean in that sample), kg m²/s².
    pub own_mean_fluctuation: Vec<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct ChuteState {
    /// Kept as JSON text in checkpoints: the contact law is an internally tagged enum, which
    /// postcard (not self-describing) cannot read back.
    #[serde(with = "config_as_json")]
    config: ChuteConfig,
    base_group: u32,
    base_top: f64,
    dmax: f64,
    area: f64,
    flow_ids: Vec<u32>,
    full_radius: Vec<f64>,
    phase: Phase,
    phase_steps: u64,
    growth_stage: u32,
    settle_steps: u64,
    flow_start_time: f64,
    layers: Option<Layers>,
    records: Vec<ChuteRecord>,
    first_flow_record: usize,
    current: Option<ChuteRecord>,
    samples_in_record: u64,
    steady_start: Option<usize>,
    outcome: Option<Outcome>,
}

mod config_as_json {
    use super::ChuteConfig;
    use serde::{Deserialize, Deserializer, Serializer};

    pub(super) fn serialize<S: Serializer>(c: &ChuteConfig, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&serde_json::to_string(c).map_err(serde::ser::Error::custom)?)
    }

    pub(super) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<ChuteConfig, D::Error> {
        let text = String::deserialize(d)?;
        serde_json::from_str(&text).map_err(serde::de::Error::custom)
    }
}

/// How a chute run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Outcome {
    /// A steady window was measured.
    Steady,
    /// The flow stopped (mean velocity below `measure.stopped_velocity` √(g d)).
    Stopped,
    /// No steady window by `measure.max_flow_time`, and the mean velocity still grew.
    Accelerating,
    /// No steady window by `measure.max_flow_time`, without a significant trend.
    Unsteady,
}

impl Outcome {
    /// Name as in summary.json.
    pub fn as_str(&self) -> &'static str {
        match self {
            Outcome::Steady => "steady",
            Outcome::Stopped => "stopped",
            Outcome::Accelerating => "accelerating",
            Outcome::Unsteady => "unsteady",
        }
    }
}

/// The inclined-chute experiment.
#[derive(Clone, Debug)]
pub struct ChuteCell {
    /// The engine (read freely; stepping goes through [`ChuteCell::advance`]).
    pub sim: Simulation,
    state: ChuteState,
}

/// Random sequential addition of discs of diameter `dia` in the periodic rectangle
/// [0, lx) × [0, ly): `attempts` tries (a bumpy base, see [`BaseKind::Bumpy`]). Candidates are
/// checked against the discs of the 3 × 3 grid cells around them (cells at least `dia` wide),
/// so the cost is linear in the attempts.
fn rsa_monolayer(lx: f64, ly: f64, dia: f64, seed: u64, attempts: usize) -> Vec<[f64; 2]> {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed ^ 0x5eed_ba5e);
    let (nx, ny) = (((lx / dia).floor() as usize).max(1), ((ly / dia).floor() as usize).max(1));
    let (cx, cy) = (lx / nx as f64, ly / ny as f64);
    let mut grid: Vec<Vec<usize>> = vec![Vec::new(); nx * ny];
    let mut out: Vec<[f64; 2]> = Vec::new();
    for _ in 0..attempts {
        let p = [rng.random::<f64>() * lx, rng.random::<f64>() * ly];
        let (i, j) = (((p[0] / cx) as usize).min(nx - 1), ((p[1] / cy) as usize).min(ny - 1));
        let mut clear = true;
        'search: for di in [nx - 1, 0, 1] {
            for dj in [ny - 1, 0, 1] {
                let cell = ((i + di) % nx) + nx * ((j + dj) % ny);
                for &k in &grid[cell] {
                    let q = out[k];
                    let mut dx = (p[0] - q[0]).abs();
                    let mut dy = (p[1] - q[1]).abs();
                    dx = dx.min(lx - dx);
                    dy = dy.min(ly - dy);
                    if dx * dx + dy * dy < dia * dia {
                        clear = false;
                        break 'search;
                    }
                }
            }
        }
        if clear {
            grid[i + nx * j].push(out.len());
            out.push(p);
        }
    }
    out
}

/// Refuses a run whose growth, settling and longest flow (`measure.max_flow_time`) take more
/// than [`MAX_STEPS`] steps of `dt`.
fn check_total_steps(config: &ChuteConfig, dt: f64, settle_steps: u64) -> Result<(), DemError> {
    let total = u64::from(config.procedure.growth_stages)
        .saturating_mul(config.procedure.growth_steps)
        .saturating_add(settle_steps)
        .saturating_add((config.max_flow_time() / dt).ceil() as u64);
    if total > MAX_STEPS {
        return Err(DemError::InvalidSetup(format!(
            "growth, settling and measure.max_flow_time = {} s make {total} steps of {dt:.3e} s, more than the \
             {MAX_STEPS} one run may take",
            config.max_flow_time()
        )));
    }
    Ok(())
}

/// Sets the time step of `sim` as `config.procedure` asks (its `time_step`, or the safety
/// factor times the critical step; `crate::driver::set_procedure_time_step`).
fn set_time_step(sim: &mut Simulation, config: &ChuteConfig) -> Result<(), DemError> {
    let p = &config.procedure;
    crate::driver::set_procedure_time_step(sim, p.time_step, p.allow_large_time_step, p.safety_factor)
}

/// Largest number of spheres in the packing a [`BaseKind::Packing`] base is cut from.
const MAX_PACKING_BASE_SPHERES: usize = 200_000;

/// The centres of a [`BaseKind::Packing`] base: spheres of radius `rb` dropped at random into
/// the cell's periodic rectangle `lx` × `ly` above a floor, settled under gravity (the flow's
/// contact law and material, gravity straight down), and the slice `base.thickness`·d thick
/// from the middle of the settled packing (two base diameters from its floor and from its free
/// surface) kept, shifted so that its lowest possible centre sits at height `rb`. The settling
/// runs for at least two free-fall times of the drop height and then until the kinetic energy
/// is below 10⁻⁶ of the packing's weight times one base diameter, or 2 s of simulated time.
fn packing_slice(config: &ChuteConfig, lx: f64, ly: f64, rb: f64) -> Result<Vec<[f64; 3]>, DemError> {
    let db = 2.0 * rb;
    let slice = config.base.thickness * config.cell.diameter;
    // The packing at rest: the slice with two base diameters below and above it (φ ≈ 0.6).
    let depth = slice + 4.0 * db;
    let volume = std::f64::consts::PI / 6.0 * db * db * db;
    let n = (0.6 * lx * ly * depth / volume).ceil();
    if n.is_nan() || n > MAX_PACKING_BASE_SPHERES as f64 {
        return Err(DemError::InvalidSetup(format!(
            "a packing base of this cell needs {n} spheres, more than {MAX_PACKING_BASE_SPHERES}: lower \
             cell.length, cell.width or base.thickness"
        )));
    }
    let n = n as usize;
    // Dropped from a loose packing (fill 0.3) twice as high.
    let drop_height = 2.0 * depth + db;
    let domain = Domain { lo: [0.0; 3], hi: [lx, ly, drop_height + db], periodic: [true, true, false] };
    let mut sc = SimConfig::new(domain, config.material, db);
    sc.contact = config.contact;
    sc.skin = config.procedure.skin * db;
    let g = config.flow.gravity;
    sc.gravity = [0.0, 0.0, -g];
    let mut sim = Simulation::new(sc)?;
    sim.add_wall(granflow_dem::wall::PlaneWall::new([0.0; 3], [0.0, 0.0, 1.0], config.material.friction))?;
    let placed = random_packing(
        &domain,
        [0.0, 0.0, rb],
        [lx, ly, drop_height],
        &[SizeClass { diameter: db, count: n }],
        0.0,
        config.cell.seed ^ 0xba5e,
        1_000_000,
    )?;
    for p in &placed {
        sim.add_particle(ParticleSpec::new(p.position, p.radius))?;
    }
    set_time_step(&mut sim, config)?;
    let dt = sim.time_step();
    let min_time = 2.0 * (2.0 * drop_height / g).sqrt();
    let weight = (0..sim.particles.len()).map(|k| sim.particles.mass[k]).sum::<f64>() * g;
    let chunk = ((0.01 * min_time / dt).ceil() as u64).max(1);
    while sim.time() < min_time || (sim.thermo().kinetic_energy > 1e-6 * weight * db && sim.time() < 2.0) {
        sim.run(chunk)?;
    }
    let p = &sim.particles;
    let top = (0..p.len()).map(|k| p.position[k][2]).fold(f64::NEG_INFINITY, f64::max);
    let mid = 0.5 * (rb + top);
    let (lo, hi) = (mid - 0.5 * slice, mid + 0.5 * slice);
    Ok((0..p.len())
        .map(|k| p.position[k])
        .filter(|x| (lo..=hi).contains(&x[2]))
        .map(|x| [x[0].rem_euclid(lx), x[1].rem_euclid(ly), x[2] - lo + rb])
        .collect())
}

/// Closes the holes of a monolayer of disc centres `discs` in the periodic rectangle
/// [0, lx) × [0, ly): every node of a square grid of spacing 0.02·`reach` that lies farther than
/// `reach` from every centre gets a centre of its own, so that afterwards every point of the plane
/// is within 1.015·`reach` of a centre. Random sequential addition stops short of jamming (its
/// coverage approaches 0.547 only as t^(-1/2), Feder 1980), and the holes it leaves let flowing
/// spheres fall through a bumpy base. Cells of the neighbour grid are at least `cell` ≥ `reach`
/// wide.
fn close_holes(discs: &mut Vec<[f64; 2]>, lx: f64, ly: f64, reach: f64, cell: f64) {
    let (nx, ny) = (((lx / cell).floor() as usize).max(1), ((ly / cell).floor() as usize).max(1));
    let (cx, cy) = (lx / nx as f64, ly / ny as f64);
    let mut grid: Vec<Vec<usize>> = vec![Vec::new(); nx * ny];
    let locate = |p: [f64; 2]| (((p[0] / cx) as usize).min(nx - 1), ((p[1] / cy) as usize).min(ny - 1));
    for (k, &p) in discs.iter().enumerate() {
        let (i, j) = locate(p);
        grid[i + nx * j].push(k);
    }
    let h = 0.02 * reach;
    let (mx, my) = ((lx / h).ceil() as usize, (ly / h).ceil() as usize);
    for b in 0..my {
        for a in 0..mx {
            let p = [(a as f64 + 0.5) * lx / mx as f64, (b as f64 + 0.5) * ly / my as f64];
            let (i, j) = locate(p);
            let mut covered = false;
            'search: for di in [nx - 1, 0, 1] {
                for dj in [ny - 1, 0, 1] {
                    for &k in &grid[((i + di) % nx) + nx * ((j + dj) % ny)] {
                        let q = discs[k];
                        let mut dx = (p[0] - q[0]).abs();
                        let mut dy = (p[1] - q[1]).abs();
                        dx = dx.min(lx - dx);
                        dy = dy.min(ly - dy);
                        if dx * dx + dy * dy <= reach * reach {
                            covered = true;
                            break 'search;
                        }
                    }
                }
            }
            if !covered {
                grid[i + nx * j].push(discs.len());
                discs.push(p);
            }
        }
    }
}

/// Where the steady tail of `series` starts, if it is steady: the last `window` values of every
/// series pass the drift test, and so do the last 2 × `window` together, all at or after
/// `first`. Returns the start of those 2 × `window` values.
pub fn steady_tail(
    series: &[&[f64]],
    first: usize,
    window: usize,
    test: &crate::steady::DriftTest,
) -> Option<usize> {
    let n = series.first()?.len();
    let start = n.checked_sub(2 * window)?;
    if start < first {
        return None;
    }
    series.iter().all(|x| test.is_steady(&x[n - window..]) && test.is_steady(&x[start..])).then_some(start)
}

impl ChuteCell {
    /// Builds the cell: the base, the flowing spheres at half size; nothing is stepped yet.
    pub fn new(config: ChuteConfig) -> Result<Self, DemError> {
        config.validate()?;
        let c = &config.cell;
        let d = c.diameter;
        let (lx, ly, lz) = (c.length * d, c.width * d, c.height * d);
        let domain = Domain { lo: [0.0; 3], hi: [lx, ly, lz], periodic: [true, true, false] };
        let mut sc = SimConfig::new(domain, config.material, d);
        sc.contact = config.contact;
        sc.skin = config.procedure.skin * d;
        sc.gravity = [0.0, 0.0, -config.flow.gravity];
        let mut sim = Simulation::new(sc)?;
        // A frictionless lid keeps a rare ballistic sphere inside the box.
        sim.add_wall(granflow_dem::wall::PlaneWall::new([0.0, 0.0, lz], [0.0, 0.0, -1.0], 0.0))?;
        let rb = 0.5 * config.base.diameter * d;
        let base_group = sim.add_group("base", Motion::Prescribed, [0.5 * lx, 0.5 * ly, rb]);
        let mut base_top: f64 = 0.0;
        match config.base.kind {
            BaseKind::Flat => {
                let (nx, ny) = (
                    (lx / (2.0 * rb)).floor().max(1.0) as usize,
                    (ly / (2.0 * rb)).floor().max(1.0) as usize,
                );
                let (sx, sy) = (lx / nx as f64, ly / ny as f64);
                for j in 0..ny {
                    for i in 0..nx {
                        let mut s = ParticleSpec::new([(i as f64 + 0.5) * sx, (j as f64 + 0.5) * sy, rb], rb);
                        s.group = base_group;
                        sim.add_particle(s)?;
                    }
                }
                base_top = 2.0 * rb;
            }
            BaseKind::Bumpy => {
                use rand::{RngExt, SeedableRng};
                let mut discs =
                    rsa_monolayer(lx, ly, 2.0 * rb, c.seed, 200 * ((lx * ly) / (rb * rb)).ceil() as usize);
                // No flowing sphere may pass the base. A sphere of the smallest flowing radius r
                // passes between base spheres (radius r_b, centre heights spread over R d) only
                // through a point whose horizontal distance to every base centre is at least
                // √((r_b + r)² − (R d)²) (the least 3-D distance at the largest height
                // difference); holes are closed down to 0.97 of that distance (0.985 with the
                // grid), and to no less than 0.4 (r_b + r) for rough bases with R d near r_b + r.
                let r_min =
                    config.size_classes().iter().map(|k| 0.5 * k.diameter).fold(f64::INFINITY, f64::min);
                let contact = rb + r_min;
                let spread = config.base.roughness * d;
                let reach = 0.97 * (contact * contact - spread * spread).max(0.16 * contact * contact).sqrt();
                close_holes(&mut discs, lx, ly, reach, (2.0 * rb).max(reach));
                let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(c.seed ^ 0xb0b0);
                for p in discs {
                    let z = rb + config.base.roughness * d * rng.random::<f64>();
                    let mut s = ParticleSpec::new([p[0], p[1], z], rb);
                    s.group = base_group;
                    sim.add_particle(s)?;
                    base_top = base_top.max(z + rb);
                }
            }
            BaseKind::Packing => {
                for x in packing_slice(&config, lx, ly, rb)? {
                    let mut s = ParticleSpec::new(x, rb);
                    s.group = base_group;
                    sim.add_particle(s)?;
                    base_top = base_top.max(x[2] + rb);
                }
            }
        }
        let full: Vec<SizeClass> = config.size_classes();
        let half: Vec<SizeClass> =
            full.iter().map(|k| SizeClass { diameter: 0.5 * k.diameter, count: k.count }).collect();
        let dmax = full.iter().map(|k| k.diameter).fold(0.0, f64::max);
        let flow_volume: f64 =
            full.iter().map(|k| k.count as f64 * std::f64::consts::PI / 6.0 * k.diameter.powi(3)).sum();
        let free_height = lz - base_top - dmax;
        let fill = flow_volume / (lx * ly * free_height);
        if free_height <= 0.0 || free_height.is_nan() || fill > 0.55 {
            return Err(DemError::InvalidSetup(format!(
                "{} flowing spheres fill {fill:.3} of the box above the base at full size (more than 0.55): \
                 raise cell.height = {} or lower cell.particles",
                c.particles, c.height
            )));
        }
        let placed = random_packing(
            &domain,
            [0.0, 0.0, base_top + 0.5 * dmax],
            [lx, ly, lz - 0.5 * dmax],
            &half,
            0.0,
            c.seed,
            1_000_000,
        )?;
        let mut flow_ids = Vec::with_capacity(placed.len());
        let mut full_radius = Vec::with_capacity(placed.len());
        for p in &placed {
            // Added at full size to take the time step of the grown packing, then shrunk.
            let k = sim.add_particle(ParticleSpec::new(p.position, 2.0 * p.radius))?;
            flow_ids.push(sim.particles.id[k]);
            full_radius.push(2.0 * p.radius);
        }
        if let granflow_dem::contact::ContactModel::Hooke(h) = &config.contact {
            let lightest =
                (0..sim.particles.len()).map(|k| sim.particles.mass[k]).fold(f64::INFINITY, f64::min);
            h.validate_damping(lightest)?;
        }
        set_time_step(&mut sim, &config)?;
        let dt = sim.time_step();
        let settle_steps = (config.procedure.settle_time / dt).ceil() as u64;
        let record_steps = config.measure.sample_every * config.measure.record_samples;
        let record_seconds = dt * record_steps as f64;
        let window_records = config.measure.min_average_time / record_seconds;
        if window_records.is_nan() || window_records < MIN_WINDOW_RECORDS as f64 {
            return Err(DemError::InvalidSetup(format!(
                "measure.sample_every × measure.record_samples = {record_steps} steps of {dt:.3e} s make one record \
                 of {record_seconds:.3e} s, so measure.min_average_time = {} s holds {window_records:.1} records; \
                 at least {MIN_WINDOW_RECORDS} are needed",
                config.measure.min_average_time
            )));
        }
        check_total_steps(&config, dt, settle_steps)?;
        for (&id, &rf) in flow_ids.iter().zip(&full_radius) {
            let k = sim.index_of(id).ok_or_else(|| DemError::InvalidSetup("sphere lost".into()))?;
            sim.set_radius(k, 0.5 * rf)?;
        }
        let state = ChuteState {
            config,
            base_group,
            base_top,
            dmax,
            area: lx * ly,
            flow_ids,
            full_radius,
            phase: Phase::Growth,
            phase_steps: 0,
            growth_stage: 0,
            settle_steps,
            flow_start_time: f64::NAN,
            layers: None,
            records: Vec::new(),
            first_flow_record: 0,
            current: None,
            samples_in_record: 0,
            steady_start: None,
            outcome: None,
        };
        Ok(ChuteCell { sim, state })
    }

    /// The config the cell was built from.
    pub fn config(&self) -> &ChuteConfig {
        &self.state.config
    }

    /// All records (taken while flowing).
    pub fn records(&self) -> &[ChuteRecord] {
        &self.state.records
    }

    /// The measurement layers (known once the flow starts).
    pub fn layers(&self) -> Option<&Layers> {
        self.state.layers.as_ref()
    }

    /// Height of the top of the base, m.
    pub fn base_top(&self) -> f64 {
        self.state.base_top
    }

    /// True when the run has ended (steady, stopped, or at the longest flowing time).
    pub fn is_finished(&self) -> bool {
        self.state.phase == Phase::Done
    }

    /// How the run ended (None while running).
    pub fn outcome(&self) -> Option<Outcome> {
        self.state.outcome
    }

    fn steps_per_record(&self) -> u64 {
        self.state.config.measure.sample_every * self.state.config.measure.record_samples
    }

    /// Where the run stands.
    pub fn progress(&self) -> Progress {
        let s = &self.state;
        let p = &s.config.procedure;
        let dt = self.sim.time_step();
        let set_up = u64::from(p.growth_stages) * p.growth_steps + s.settle_steps;
        let flow_steps = (s.config.measure.min_flow_time / dt).ceil() as u64;
        let done_flow = self.flow_time().max(0.0) / dt;
        let estimate = set_up + flow_steps.max(done_flow as u64 + self.steps_per_record());
        Progress {
            phase: s.phase,
            step: self.sim.step_count(),
            estimated_total_steps: if s.phase == Phase::Done { self.sim.step_count() } else { estimate },
            shear_time: self.flow_time(),
        }
    }

    fn flow_time(&self) -> f64 {
        if self.state.flow_start_time.is_nan() { -1.0 } else { self.sim.time() - self.state.flow_start_time }
    }

    /// Advances at most `max_steps` steps (fewer at the end).
    pub fn advance(&mut self, max_steps: u64) -> Result<(), DemError> {
        let mut left = max_steps;
        while left > 0 && self.state.phase != Phase::Done {
            match self.state.phase {
                Phase::Growth => {
                    let p = self.state.config.procedure;
                    if self.state.phase_steps == 0 {
                        let stage = self.state.growth_stage + 1;
                        let factor = 0.5 + 0.5 * f64::from(stage) / f64::from(p.growth_stages);
                        for (&id, &rf) in self.state.flow_ids.iter().zip(&self.state.full_radius) {
                            if let Some(k) = self.sim.index_of(id) {
                                self.sim.set_radius(k, factor * rf)?;
                            }
                        }
                    }
                    let n = (p.growth_steps - self.state.phase_steps).min(left);
                    self.sim.run(n)?;
                    self.check_inside("growth")?;
                    left -= n;
                    self.state.phase_steps += n;
                    if self.state.phase_steps == p.growth_steps {
                        self.state.phase_steps = 0;
                        self.state.growth_stage += 1;
                        if self.state.growth_stage == p.growth_stages {
                            self.state.phase = Phase::Settling;
                        }
                    }
                }
                Phase::Settling => {
                    let n = (self.state.settle_steps - self.state.phase_steps).min(left);
                    self.sim.run(n)?;
                    left -= n;
                    self.state.phase_steps += n;
                    if self.state.phase_steps >= self.state.settle_steps {
                        self.check_inside("settling")?;
                        self.start_flow()?;
                    }
                }
                Phase::Flowing => {
                    let every = self.state.config.measure.sample_every;
                    let n = (every - self.state.phase_steps % every).min(left);
                    self.sim.run(n)?;
                    left -= n;
                    self.state.phase_steps += n;
                    if self.state.phase_steps.is_multiple_of(every) {
                        self.sample()?;
                    }
                }
                _ => {
                    self.state.phase = Phase::Done;
                }
            }
        }
        Ok(())
    }

    /// A sphere below the base or above the lid means a blown-up set-up.
    fn check_inside(&self, phase: &str) -> Result<(), DemError> {
        let p = &self.sim.particles;
        let lz = self.state.config.cell.height * self.state.config.cell.diameter;
        for k in 0..p.len() {
            let z = p.position[k][2];
            if self.sim.is_free(k) && !(z > 0.0 && z < lz) {
                return Err(DemError::InvalidSetup(format!(
                    "sphere {} left the box during {phase} (z = {z} m): lower cell.particles, raise cell.height or \
                     procedure.growth_stages",
                    p.id[k]
                )));
            }
        }
        Ok(())
    }

    fn start_flow(&mut self) -> Result<(), DemError> {
        let f = self.state.config.flow;
        let theta = f.angle_deg.to_radians();
        self.sim.set_gravity([f.gravity * theta.sin(), 0.0, -f.gravity * theta.cos()])?;
        let p = &self.sim.particles;
        let top = (0..p.len())
            .filter(|&k| self.sim.is_free(k))
            .map(|k| p.position[k][2] + p.radius[k])
            .fold(self.state.base_top, f64::max);
        let d = self.state.config.cell.diameter;
        let lz = self.state.config.cell.height * d;
        let reach = (top + 3.0 * d).min(lz) - self.state.base_top;
        let count = (reach / self.state.dmax).ceil().max(1.0) as usize;
        self.state.layers = Some(Layers {
            base: self.state.base_top,
            thickness: self.state.dmax,
            count,
            area: self.state.area,
        });
        self.state.phase = Phase::Flowing;
        self.state.phase_steps = 0;
        self.state.flow_start_time = self.sim.time();
        self.state.first_flow_record = self.state.records.len();
        Ok(())
    }

    /// One sample of the flowing phase; closes a record every `record_samples` samples.
    fn sample(&mut self) -> Result<(), DemError> {
        let layers = self.state.layers.ok_or_else(|| DemError::InvalidSetup("no layers".into()))?;
        let p = &self.sim.particles;
        let (mut m, mut mu, mut mu2) = (0.0, 0.0, 0.0);
        for k in 0..p.len() {
            if self.sim.is_free(k) {
                let v = p.velocity[k];
                m += p.mass[k];
                mu += p.mass[k] * v[0];
                mu2 += p.mass[k] * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
            }
        }
        let mut one = vec![LayerSums::default(); layers.count];
        layers.accumulate(&self.sim, &mut one);
        let closes_record = self.state.samples_in_record + 1 == self.state.config.measure.record_samples;
        // Coordination number: contact ends on flowing spheres (a base contact counts once),
        // taken at the record's last sample only (the contact walk costs a force pass's worth).
        let coordination = if closes_record {
            let ends: usize = self
                .sim
                .contacts()
                .map(|c| usize::from(self.sim.is_free(c.index_a)) + usize::from(self.sim.is_free(c.index_b)))
                .sum();
            ends as f64 / self.state.flow_ids.len() as f64
        } else {
            0.0
        };
        let (time, flow_time) = (self.sim.time(), self.flow_time());
        let rec = self.state.current.get_or_insert_with(|| ChuteRecord {
            time,
            flow_time,
            phase: Phase::Flowing,
            mean_velocity: 0.0,
            kinetic_energy: 0.0,
            coordination_number: 0.0,
            layers: vec![LayerSums::default(); layers.count],
            own_mean_fluctuation: vec![0.0; layers.count],
        });
        rec.time = time;
        rec.flow_time = flow_time;
        rec.mean_velocity += mu / m;
        rec.kinetic_energy += 0.5 * mu2 / m;
        rec.coordination_number = coordination;
        for (l, s) in one.iter().enumerate() {
            rec.layers[l].add(s);
            if s.mass > 0.0 {
                // Σ m (u − ū)² = Σ m u² − (Σ m u)²/Σ m, per component, ū this sample's mean.
                rec.own_mean_fluctuation[l] += (s.mux2 - s.mux * s.mux / s.mass)
                    + (s.muy2 - s.muy * s.muy / s.mass)
                    + (s.muz2 - s.muz * s.muz / s.mass);
            }
        }
        self.state.samples_in_record += 1;
        let samples = self.state.config.measure.record_samples;
        if self.state.samples_in_record == samples {
            let mut rec =
                self.state.current.take().ok_or_else(|| DemError::InvalidSetup("no record".into()))?;
            let n = samples as f64;
            rec.mean_velocity /= n;
            rec.kinetic_energy /= n;
            if !(rec.mean_velocity.is_finite() && rec.kinetic_energy.is_finite()) {
                return Err(DemError::InvalidSetup(format!(
                    "non-finite record at t = {time} s (mean velocity {}, kinetic energy {})",
                    rec.mean_velocity, rec.kinetic_energy
                )));
            }
            self.state.records.push(rec);
            self.state.samples_in_record = 0;
            self.check_end();
        }
        Ok(())
    }

    /// Changes the run-length keys (`measure.min_flow_time`, `min_average_time`,
    /// `max_flow_time`), e.g. to extend a finished or resumed run: a finished run is judged
    /// again by the new keys on the records it has, and flows on if they do not end it.
    pub fn set_run_length(&mut self, measure: &ChuteMeasure) -> Result<(), DemError> {
        let mut cfg = self.state.config.clone();
        cfg.measure.min_flow_time = measure.min_flow_time;
        cfg.measure.min_average_time = measure.min_average_time;
        cfg.measure.max_flow_time = measure.max_flow_time;
        cfg.validate()?;
        check_total_steps(&cfg, self.sim.time_step(), self.state.settle_steps)?;
        let changed = cfg.measure != self.state.config.measure;
        self.state.config = cfg;
        if changed && self.state.phase == Phase::Done {
            self.state.phase = Phase::Flowing;
            self.state.outcome = None;
            self.state.steady_start = None;
            self.check_end();
        }
        Ok(())
    }

    fn check_end(&mut self) {
        let s = &self.state;
        let m = &s.config.measure;
        let flow = &s.records[s.first_flow_record..];
        let last = flow.last().map_or(0.0, |r| r.flow_time);
        let g = s.config.flow.gravity;
        let d = s.config.cell.diameter;
        let scale = (g * d).sqrt();
        if last >= m.min_flow_time
            && flow.last().is_some_and(|r| r.mean_velocity.abs() < m.stopped_velocity * scale)
        {
            self.finish(Outcome::Stopped, None);
            return;
        }
        if last >= m.min_flow_time {
            // The last 2L records (L = the shortest averaging window) are steady when the last L
            // pass the drift test and so do all 2L together: a flow approaching its steady state
            // slowly (exponentially, over several seconds) can look flat within one window, not
            // against the window before it. Only records after min_flow_time count.
            let dt_rec = self.sim.time_step() * self.steps_per_record() as f64;
            let window = ((m.min_average_time / dt_rec).ceil() as usize).max(2 * crate::steady::MIN_BLOCKS);
            let first = flow.iter().position(|r| r.flow_time >= m.min_flow_time).unwrap_or(flow.len());
            let u: Vec<f64> = flow.iter().map(|r| r.mean_velocity).collect();
            let ke: Vec<f64> = flow.iter().map(|r| r.kinetic_energy).collect();
            if let Some(start) = steady_tail(&[&u, &ke], first, window, &m.drift) {
                self.finish(Outcome::Steady, Some(s.first_flow_record + start));
                return;
            }
        }
        if last >= s.config.max_flow_time() {
            let half = flow.len() / 2;
            let t: Vec<f64> = flow[half..].iter().map(|r| r.flow_time).collect();
            let u: Vec<f64> = flow[half..].iter().map(|r| r.mean_velocity).collect();
            let (slope, _) = crate::measure::linear_fit(&t, &u);
            let b = block_average(&u);
            let span = t.last().copied().unwrap_or(0.0) - t.first().copied().unwrap_or(0.0);
            let outcome = if slope * span > 2.0 * b.std_err.max(1e-12) && slope > 0.0 {
                Outcome::Accelerating
            } else {
                Outcome::Unsteady
            };
            let start = self.state.first_flow_record + half;
            self.finish(outcome, Some(start));
        }
    }

    fn finish(&mut self, outcome: Outcome, start: Option<usize>) {
        self.state.outcome = Some(outcome);
        self.state.steady_start = start;
        self.state.phase = Phase::Done;
    }

    /// Serialises the engine and the experiment (restorable bit for bit) with a caller blob.
    pub fn to_checkpoint(&self, extra: &[u8]) -> Result<Vec<u8>, DemError> {
        let blob = postcard::to_allocvec(&(&self.state, extra))
            .map_err(|e| DemError::Checkpoint(format!("chute state: {e}")))?;
        checkpoint::to_bytes(&self.sim, &blob)
    }

    /// Restores a cell and the caller blob.
    pub fn from_checkpoint(bytes: &[u8]) -> Result<(Self, Vec<u8>), DemError> {
        let (sim, blob) = checkpoint::from_bytes(bytes)?;
        let (state, extra): (ChuteState, Vec<u8>) =
            postcard::from_bytes(&blob).map_err(|e| DemError::Checkpoint(format!("chute state: {e}")))?;
        Ok((Self { sim, state }, extra))
    }

    /// The records of the averaging window (steady window, or the last half of the flowing
    /// records when none was steady).
    fn window(&self) -> &[ChuteRecord] {
        let s = &self.state;
        let start =
            s.steady_start.unwrap_or(s.first_flow_record + (s.records.len() - s.first_flow_record) / 2);
        &s.records[start.min(s.records.len())..]
    }

    /// The profiles and the summary of the averaging window; an error before the run ends.
    pub fn summary(&self) -> Result<ChuteSummary, DemError> {
        let s = &self.state;
        let outcome = s.outcome.ok_or_else(|| DemError::InvalidSetup("the run has not finished".into()))?;
        let layers = s.layers.ok_or_else(|| DemError::InvalidSetup("the flow never started".into()))?;
        let w = self.window();
        if w.len() < 2 {
            return Err(DemError::InvalidSetup("fewer than two records to average".into()));
        }
        let c = &s.config;
        let (g, d) = (c.flow.gravity, c.cell.diameter);
        let theta = c.flow.angle_deg.to_radians();
        // Per record and layer: v_s, u, T (about the time mean of the window), T (own mean).
        let nl = layers.count;
        let mut total = vec![LayerSums::default(); nl];
        for r in w {
            for (t, l) in total.iter_mut().zip(&r.layers) {
                t.add(l);
            }
        }
        let mean_u: Vec<f64> =
            total.iter().map(|t| if t.mass > 0.0 { t.mux / t.mass } else { f64::NAN }).collect();
        // Per-record values give the standard errors (block averaging over the window); the
        // values themselves are the window's ratios of sums (Eq. 3.6a, 3.11: mass-weighted over
        // all samples), as in the plane-shear cell.
        let estimate = |value: f64, per_record: Vec<f64>| -> Estimate {
            let x: Vec<f64> = per_record.into_iter().filter(|x| x.is_finite()).collect();
            if x.len() < 2 || !value.is_finite() {
                return Estimate::new(value, f64::NAN);
            }
            Estimate::new(value, block_average(&x).std_err)
        };
        let solid_fraction =
            |s: &LayerSums| s.volume / (s.samples.max(1) as f64 * layers.area * layers.thickness);
        let velocity = |s: &LayerSums| s.mux / s.mass;
        // Eq. 3.6: fluctuations about the window's mean velocity of the layer.
        let temperature = |s: &LayerSums, u: f64| {
            ((s.mux2 - 2.0 * u * s.mux + u * u * s.mass) + s.muy2 + s.muz2) / (3.0 * s.mass)
        };
        let mut rows: Vec<ChuteLayer> = (0..nl)
            .map(|l| {
                let per = |f: &dyn Fn(&ChuteRecord) -> f64| -> Vec<f64> { w.iter().map(f).collect() };
                let own_sum: f64 = w.iter().map(|r| r.own_mean_fluctuation[l]).sum();
                ChuteLayer {
                    z: layers.center(l) - layers.base,
                    solid_fraction: estimate(
                        solid_fraction(&total[l]),
                        per(&|r| solid_fraction(&r.layers[l])),
                    ),
                    velocity: estimate(velocity(&total[l]), per(&|r| velocity(&r.layers[l]))),
                    temperature: estimate(
                        temperature(&total[l], mean_u[l]),
                        per(&|r| temperature(&r.layers[l], mean_u[l])),
                    ),
                    temperature_own_mean: estimate(
                        own_sum / (3.0 * total[l].mass),
                        per(&|r| r.own_mean_fluctuation[l] / (3.0 * r.layers[l].mass)),
                    ),
                }
            })
            .collect();
        // Flow depth: solids volume per area over the bulk solid fraction.
        let solids: f64 =
            rows.iter().map(|r| r.solid_fraction.value * layers.thickness).filter(|x| x.is_finite()).sum();
        let mut bulk =
            rows.iter().map(|r| r.solid_fraction.value).filter(|x| x.is_finite()).fold(0.0, f64::max);
        if !(bulk > 0.0 && solids > 0.0) {
            return Err(DemError::InvalidSetup(
                "the layers of the averaging window hold no solids (every sphere left the flow?)".into(),
            ));
        }
        let mut depth = solids / bulk;
        // Fixed point of H = solids / ⟨v_s⟩(0.2 H … 0.8 H); stops when H no longer changes (the
        // selection of layers is discrete: it settles in a few steps, or cycles between two
        // selections, and then the last H is kept).
        for _ in 0..50 {
            let sel: Vec<f64> = rows
                .iter()
                .filter(|r| r.z >= 0.2 * depth && r.z <= 0.8 * depth)
                .map(|r| r.solid_fraction.value)
                .collect();
            if sel.is_empty() {
                break;
            }
            bulk = sel.iter().sum::<f64>() / sel.len() as f64;
            let next = solids / bulk;
            let settled = (next - depth).abs() <= 1e-12 * depth;
            depth = next;
            if settled {
                break;
            }
        }
        // Drop the empty layers above the flow.
        while rows.last().is_some_and(|r| !(r.solid_fraction.value > 0.0 && r.velocity.value.is_finite())) {
            rows.pop();
        }
        let vscale = (g * depth * theta.sin()).sqrt();
        let tscale = g * d * theta.cos();
        let surface = rows
            .iter()
            .rev()
            .find(|r| r.z <= depth && r.velocity.std_err.is_finite())
            .map_or(Estimate::new(f64::NAN, f64::NAN), |r| r.velocity);
        let slip = rows.first().map_or(Estimate::new(f64::NAN, f64::NAN), |r| r.velocity);
        let flow_u: Vec<f64> = w.iter().map(|r| r.mean_velocity).collect();
        let flow_ke: Vec<f64> = w.iter().map(|r| r.kinetic_energy).collect();
        let cn: Vec<f64> = w.iter().map(|r| r.coordination_number).collect();
        let est = |x: &[f64]| {
            let b = block_average(x);
            Estimate::new(b.mean, b.std_err)
        };
        let u_mean = est(&flow_u);
        let mass: f64 = s
            .flow_ids
            .iter()
            .filter_map(|&id| self.sim.index_of(id))
            .map(|k| self.sim.particles.mass[k])
            .sum();
        let width = c.cell.width * d;
        let length = c.cell.length * d;
        let trend = {
            let t: Vec<f64> = w.iter().map(|r| r.flow_time).collect();
            crate::measure::linear_fit(&t, &flow_u).0
        };
        for (name, v) in [
            ("depth", depth),
            ("slip_velocity", slip.value),
            ("surface_velocity", surface.value),
            ("mean_velocity", u_mean.value),
        ] {
            if !v.is_finite() {
                return Err(DemError::InvalidSetup(format!(
                    "the chute summary has a non-finite {name} ({v}): the averaging window is empty or the run blew up"
                )));
            }
        }
        Ok(ChuteSummary {
            steady_state_found: outcome == Outcome::Steady,
            outcome: outcome.as_str(),
            angle_deg: c.flow.angle_deg,
            diameter: d,
            depth,
            depth_ratio: depth / d,
            mean_solid_fraction: bulk,
            slip_velocity: slip,
            surface_velocity: surface,
            slip_velocity_hat: Estimate::new(slip.value / vscale, slip.std_err / vscale),
            surface_velocity_hat: Estimate::new(surface.value / vscale, surface.std_err / vscale),
            mean_velocity: u_mean,
            // Mass flow rate per unit width ∫ ρ v_s u dz = (mass per bed area) × the
            // mass-weighted mean velocity, kg/(m s).
            mass_flow_rate: Estimate::new(
                mass * u_mean.value / (length * width),
                mass * u_mean.std_err / (length * width),
            ),
            kinetic_energy: est(&flow_ke),
            coordination_number: est(&cn),
            velocity_trend: trend,
            window_start_time: w.first().map_or(f64::NAN, |r| r.flow_time),
            window_end_time: w.last().map_or(f64::NAN, |r| r.flow_time),
            window_records: w.len(),
            flowing_spheres: s.flow_ids.len(),
            time_step: self.sim.time_step(),
            steps: self.sim.step_count(),
            velocity_scale: vscale,
            temperature_scale: tscale,
            layers: rows,
        })
    }
}

/// One layer of the steady profile.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ChuteLayer {
    /// Height of the layer centre above the top of the base, m.
    pub z: f64,
    /// Solid fraction (Eq. 3.11).
    pub solid_fraction: Estimate,
    /// Mean x-velocity (Eq. 3.6a), m/s.
    pub velocity: Estimate,
    /// Granular temperature about the layer's time-averaged mean (Eq. 3.6), m²/s².
    pub temperature: Estimate,
    /// Granular temperature about each sample's own layer mean, m²/s².
    pub temperature_own_mean: Estimate,
}

/// The summary of a chute run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ChuteSummary {
    /// Whether a steady window was measured.
    pub steady_state_found: bool,
    /// `steady`, `stopped`, `accelerating` or `unsteady` ([`Outcome`]).
    pub outcome: &'static str,
    /// Inclination θ, degrees.
    pub angle_deg: f64,
    /// Mean diameter d, m.
    pub diameter: f64,
    /// Flow depth H, m (solids volume per area over the bulk solid fraction).
    pub depth: f64,
    /// H/d.
    pub depth_ratio: f64,
    /// Bulk solid fraction (layers between 0.2 H and 0.8 H).
    pub mean_solid_fraction: f64,
    /// Mean velocity of the lowest layer, m/s.
    pub slip_velocity: Estimate,
    /// Mean velocity of the highest layer below H (with enough records for an error), m/s.
    pub surface_velocity: Estimate,
    /// Slip velocity / √(g H sin θ) (Eq. 6.22j).
    pub slip_velocity_hat: Estimate,
    /// Surface velocity / √(g H sin θ).
    pub surface_velocity_hat: Estimate,
    /// Mass-weighted mean velocity of all flowing spheres, m/s.
    pub mean_velocity: Estimate,
    /// Mass flow rate per unit width, kg/(m s).
    pub mass_flow_rate: Estimate,
    /// Kinetic energy per mass, J/kg.
    pub kinetic_energy: Estimate,
    /// Contacts per flowing sphere.
    pub coordination_number: Estimate,
    /// Slope of the mean velocity against time over the window, m/s².
    pub velocity_trend: f64,
    /// Window start (time since the flow started), s.
    pub window_start_time: f64,
    /// Window end, s.
    pub window_end_time: f64,
    /// Records in the window.
    pub window_records: usize,
    /// Flowing spheres.
    pub flowing_spheres: usize,
    /// Δt, s.
    pub time_step: f64,
    /// Steps taken.
    pub steps: u64,
    /// √(g H sin θ), m/s.
    pub velocity_scale: f64,
    /// g d cos θ, m²/s².
    pub temperature_scale: f64,
    /// The layer profile.
    pub layers: Vec<ChuteLayer>,
}

/// The columns of a chute's `profile.csv`, in order: the dimensionless profile of Eq. 6.22j
/// (what `granflow incline --compare` reads) with errors, then the SI columns.
pub const PROFILE_COLUMNS: [&str; 16] = [
    "Z",
    "v_s",
    "v_s_err",
    "u_hat",
    "u_hat_err",
    "T_hat",
    "T_hat_err",
    "T_own_hat",
    "T_own_hat_err",
    "z_m",
    "u_m_per_s",
    "u_m_per_s_err",
    "T_m2_per_s2",
    "T_m2_per_s2_err",
    "T_own_m2_per_s2",
    "T_own_m2_per_s2_err",
];

impl ChuteSummary {
    /// One row of [`PROFILE_COLUMNS`] per layer (NaN where a value or error is undefined):
    /// Z = z/H, û = u/√(g H sin θ), T̂ = T/(g d cos θ) (Eq. 6.22j).
    pub fn profile_rows(&self) -> Vec<[f64; 16]> {
        let (vs, ts) = (self.velocity_scale, self.temperature_scale);
        self.layers
            .iter()
            .map(|l| {
                [
                    l.z / self.depth,
                    l.solid_fraction.value,
                    l.solid_fraction.std_err,
                    l.velocity.value / vs,
                    l.velocity.std_err / vs,
                    l.temperature.value / ts,
                    l.temperature.std_err / ts,
                    l.temperature_own_mean.value / ts,
                    l.temperature_own_mean.std_err / ts,
                    l.z,
                    l.velocity.value,
                    l.velocity.std_err,
                    l.temperature.value,
                    l.temperature.std_err,
                    l.temperature_own_mean.value,
                    l.temperature_own_mean.std_err,
                ]
            })
            .collect()
    }

    /// The summary as a flat JSON object: each averaged value `x` as `x` and `x_err` (the
    /// convention of every granflow summary), without the layers (they are the profile).
    pub fn flat_json(&self) -> Result<serde_json::Value, DemError> {
        let v =
            serde_json::to_value(self).map_err(|e| DemError::InvalidSetup(format!("chute summary: {e}")))?;
        let mut out = serde_json::Map::new();
        if let serde_json::Value::Object(m) = v {
            for (k, x) in m {
                match x {
                    _ if k == "layers" => {}
                    serde_json::Value::Object(e) if e.contains_key("value") && e.contains_key("std_err") => {
                        out.insert(format!("{k}_err"), e["std_err"].clone());
                        out.insert(k, e["value"].clone());
                    }
                    other => {
                        out.insert(k, other);
                    }
                }
            }
        }
        Ok(serde_json::Value::Object(out))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::steady::DriftTest;

    /// A deterministic, zero-mean noise of amplitude 0.05 (a fixed pseudo-random sequence).
    fn noise(k: usize) -> f64 {
        let x = ((k as f64 * 12.9898).sin() * 43758.5453).fract();
        0.1 * (x - 0.5)
    }

    /// After [`close_holes`] no point of the plane is farther than 1.015·reach from a centre
    /// (checked on a grid finer than the sweep's and offset from it), while random sequential
    /// addition alone leaves such holes.
    #[test]
    fn closing_the_holes_covers_the_plane() {
        let (lx, ly, dia) = (7.0, 4.0, 1.0);
        let reach = 0.97 * dia;
        let farthest = |discs: &[[f64; 2]]| -> f64 {
            let mut worst: f64 = 0.0;
            for b in 0..200 {
                for a in 0..350 {
                    let p = [(a as f64 + 0.37) * lx / 350.0, (b as f64 + 0.61) * ly / 200.0];
                    let near = discs
                        .iter()
                        .map(|q| {
                            let dx = (p[0] - q[0]).abs().min(lx - (p[0] - q[0]).abs());
                            let dy = (p[1] - q[1]).abs().min(ly - (p[1] - q[1]).abs());
                            (dx * dx + dy * dy).sqrt()
                        })
                        .fold(f64::INFINITY, f64::min);
                    worst = worst.max(near);
                }
            }
            worst
        };
        let mut discs = rsa_monolayer(lx, ly, dia, 1, 200 * 112);
        assert!(farthest(&discs) > reach, "random addition alone should leave a hole here");
        close_holes(&mut discs, lx, ly, reach, dia);
        let worst = farthest(&discs);
        assert!(worst <= 1.015 * reach, "a point {worst} from every centre (reach {reach})");
    }

    #[test]
    fn a_steady_tail_is_found_and_a_slow_approach_is_not() {
        let test = DriftTest { z: 2.0, relative_tolerance: 0.0 };
        // Flat with noise from the start: steady as soon as 2 windows exist after `first`.
        let flat: Vec<f64> = (0..400).map(|k| 1.0 + noise(k)).collect();
        assert_eq!(steady_tail(&[&flat], 100, 100, &test), Some(200));
        assert_eq!(steady_tail(&[&flat[..250]], 100, 100, &test), None);
        // A slow exponential approach, 1 − e^{−k/τ}, τ = 150 records: each window of 100 looks
        // nearly flat late on, but the two together still rise.
        let slow: Vec<f64> = (0..400).map(|k| 1.0 - (-(k as f64) / 150.0).exp() + 0.2 * noise(k)).collect();
        assert_eq!(steady_tail(&[&slow], 100, 100, &test), None);
        // A steady series beside a drifting one is not steady.
        let ramp: Vec<f64> = (0..400).map(|k| k as f64 * 1e-3 + noise(k)).collect();
        assert_eq!(steady_tail(&[&flat, &ramp], 100, 100, &test), None);
    }
}
