//! Building the cell (App. A.4): cylindrical walls, rough plates of concentric sphere rings,
//! random generation of the flowing spheres at half size, growth to full size.

use std::collections::HashMap;
use std::f64::consts::PI;

use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

use crate::servo::PlateServo;
use granflow_dem::contact::ContactModel;
use granflow_dem::domain::Domain;
use granflow_dem::error::DemError;
use granflow_dem::group::Motion;
use granflow_dem::particles::ParticleSpec;
use granflow_dem::sim::{SimConfig, Simulation};
use granflow_dem::vec3::Vec3;
use granflow_dem::wall::{CylinderSide, CylinderWall};

use super::*;

/// Geometry derived from the config.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct Geometry {
    pub(crate) d: f64,
    pub(crate) inner_radius: f64,
    pub(crate) outer_radius: f64,
    /// R = (R_o + R_i)/2, m.
    pub(crate) mean_radius: f64,
    /// A_h = π (R_o² − R_i²), m².
    pub(crate) area: f64,
    pub(crate) dmax: f64,
    /// V_s: flowing spheres + one plate's spheres, m³.
    pub(crate) solids_volume: f64,
    pub(crate) plate_spheres: usize,
    /// s = sign ω_z.
    pub(crate) sign: f64,
}

/// One flowing particle as generated: centre and full-size radius (the seam where a later step
/// turns a fraction of them into clumps of the same volume, App. A.4 `frac_cl`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FlowingSphere {
    /// Centre, m.
    pub position: Vec3,
    /// Full-size radius, m.
    pub radius: f64,
}

/// Most consecutive rejected trials of the random placement of one sphere.
const MAX_ATTEMPTS: usize = 1_000_000;

/// The (x, y) centres of one rough plate's spheres (App. A.4 `rough_topsurface`): rings at
/// r_m = R_o − d/2 − (m − 1) d for m = 1 … ⌊(R_o − R_i)/d⌋, each with
/// ⌊2π / (2 atan(r / √(r_m² − r²)))⌋ spheres of radius r = d/2 at angles 2π(n − 1)/num (each
/// sphere subtends 2 atan(r/PL) seen from the axis, PL the tangent length); a ring of radius
/// below r is one sphere on the axis.
pub fn plate_ring_positions(inner_radius: f64, outer_radius: f64, diameter: f64) -> Vec<[f64; 2]> {
    let r = 0.5 * diameter;
    let rings = ((outer_radius - inner_radius) / diameter + 1e-9).floor() as usize;
    let mut out = Vec::new();
    for m in 0..rings {
        let rr = outer_radius - r - m as f64 * diameter;
        if rr < r * (1.0 - 1e-9) {
            out.push([0.0, 0.0]);
            continue;
        }
        let pl = (rr * rr - r * r).max(0.0).sqrt();
        let incr1 = 2.0 * (r / pl).atan();
        let num = (2.0 * PI / incr1).floor().max(1.0) as usize;
        let incr2 = 2.0 * PI / num as f64;
        out.extend((0..num).map(|n| {
            let t = incr2 * n as f64;
            [rr * t.cos(), rr * t.sin()]
        }));
    }
    out
}

/// The flowing spheres of a config: random non-overlapping centres in the annulus
/// R_i + ρ ≤ r ≤ R_o − ρ, d + ρ ≤ z ≤ H − d − ρ for spheres of half their full radius ρ
/// (App. A.4 generates at half size between the plates, `gen … z d_ H_d`, then `ini rad mult
/// 2`), placed largest first; the radii returned are the full ones. Depends only on the config
/// (sizes, geometry, `cell.seed`).
pub fn generate_flowing_spheres(config: &RingShearConfig) -> Result<Vec<FlowingSphere>, DemError> {
    let c = &config.cell;
    let d = c.diameter;
    let classes = config.size_classes();
    let mut full: Vec<f64> = Vec::with_capacity(c.particles);
    for k in &classes {
        full.extend(std::iter::repeat_n(0.5 * k.diameter, k.count));
    }
    full.sort_by(|a, b| b.total_cmp(a));
    let rmax_half = 0.5 * full.first().copied().unwrap_or(0.5 * d);
    let cell = 2.0 * rmax_half;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(c.seed);
    let mut grid: HashMap<(i64, i64, i64), Vec<u32>> = HashMap::new();
    let key = |x: Vec3| -> (i64, i64, i64) {
        ((x[0] / cell).floor() as i64, (x[1] / cell).floor() as i64, (x[2] / cell).floor() as i64)
    };
    let mut placed: Vec<FlowingSphere> = Vec::with_capacity(full.len());
    let mut half: Vec<f64> = Vec::with_capacity(full.len());
    for &rf in &full {
        let rho = 0.5 * rf;
        let (a, b) = (c.inner_radius + rho, c.outer_radius - rho);
        let (z0, z1) = (d + rho, c.height - d - rho);
        if !(b > a && z1 > z0) {
            return Err(DemError::InvalidSetup(format!(
                "a sphere of half-size radius {rho:.3e} m does not fit between the walls and the plates"
            )));
        }
        let mut attempts = 0;
        loop {
            attempts += 1;
            if attempts > MAX_ATTEMPTS {
                return Err(DemError::InsertionFailed {
                    placed: placed.len(),
                    requested: full.len(),
                    attempts: MAX_ATTEMPTS,
                });
            }
            // Uniform in the annulus: r² uniform in [a², b²].
            let u: f64 = rng.random();
            let t: f64 = rng.random::<f64>() * 2.0 * PI;
            let w: f64 = rng.random();
            let rr = (a * a + u * (b * b - a * a)).sqrt();
            let x = [rr * t.cos(), rr * t.sin(), z0 + w * (z1 - z0)];
            let k = key(x);
            let mut free = true;
            'search: for i in -1..=1 {
                for j in -1..=1 {
                    for l in -1..=1 {
                        if let Some(list) = grid.get(&(k.0 + i, k.1 + j, k.2 + l)) {
                            for &q in list {
                                let p = placed[q as usize].position;
                                let s = rho + half[q as usize];
                                let dd = [x[0] - p[0], x[1] - p[1], x[2] - p[2]];
                                if dd[0] * dd[0] + dd[1] * dd[1] + dd[2] * dd[2] < s * s {
                                    free = false;
                                    break 'search;
                                }
                            }
                        }
                    }
                }
            }
            if free {
                grid.entry(k).or_default().push(placed.len() as u32);
                placed.push(FlowingSphere { position: x, radius: rf });
                half.push(rho);
                break;
            }
        }
    }
    Ok(placed)
}

impl RingShearCell {
    /// Builds the cell (walls, plates and the flowing spheres at half size); nothing is
    /// stepped yet.
    pub fn new(config: RingShearConfig) -> Result<Self, DemError> {
        config.validate()?;
        let c = &config.cell;
        let d = c.diameter;
        let r = 0.5 * d;
        let (ri, ro, h) = (c.inner_radius, c.outer_radius, c.height);
        let classes = config.size_classes();
        let flow_volume: f64 = classes.iter().map(|k| k.count as f64 * PI / 6.0 * k.diameter.powi(3)).sum();
        let area = PI * (ro * ro - ri * ri);
        let free_volume = area * (h - 2.0 * d);
        let fill = flow_volume / free_volume;
        if fill > 0.64 {
            return Err(DemError::InvalidSetup(format!(
                "{} flowing spheres fill {fill:.3} of the annulus between the plates at full size (more than \
                 random close packing, 0.64): raise cell.height = {h} m or lower cell.particles",
                c.particles
            )));
        }
        let placed = generate_flowing_spheres(&config)?;
        let m = 2.0 * d;
        let domain = Domain { lo: [-ro - m, -ro - m, -m], hi: [ro + m, ro + m, h + m], periodic: [false; 3] };
        let mut sc = SimConfig::new(domain, config.material, d);
        sc.contact =
            ContactModel::HertzMindlin { damping: config.contact.damping, mixing: config.contact.mixing };
        sc.skin = config.procedure.skin * d;
        let mut sim = Simulation::new(sc)?;
        sim.add_wall(CylinderWall::new([0.0; 3], [0.0, 0.0, 1.0], ro, CylinderSide::Inside, 0.0))?;
        if ri > 0.0 {
            sim.add_wall(CylinderWall::new([0.0; 3], [0.0, 0.0, 1.0], ri, CylinderSide::Outside, 0.0))?;
        }
        let bottom = sim.add_group("bottom", Motion::Prescribed, [0.0, 0.0, r]);
        let top = sim.add_group("top", Motion::Prescribed, [0.0, 0.0, h - r]);
        let ring = plate_ring_positions(ri, ro, d);
        for (g, z) in [(bottom, r), (top, h - r)] {
            for p in &ring {
                let mut s = ParticleSpec::new([p[0], p[1], z], r);
                s.group = g;
                sim.add_particle(s)?;
            }
        }
        let mut flow_ids = Vec::with_capacity(placed.len());
        let mut full_radius = Vec::with_capacity(placed.len());
        // Clumps replace a fraction of the generated spheres (App. A.4 `frac_cl`), each of the
        // sphere's volume, centred on it, randomly oriented.
        let (shape, plan) = match &config.clumps {
            Some(c) => (Some(c.shape("clumps")?), c.plan(placed.len())),
            None => (None, vec![None; placed.len()]),
        };
        let mut clumps = Vec::new();
        for (p, q) in placed.iter().zip(plan) {
            // Added at full size to take the time step of the grown packing, then shrunk.
            match (q, &shape) {
                (Some(q), Some(shape)) => {
                    sim.add_sphere_or_clump(ParticleSpec::new(p.position, p.radius), Some((shape, q)))?;
                    let b = sim.bodies().len() - 1;
                    clumps.push(sim.bodies().id[b]);
                }
                _ => {
                    let k = sim.add_particle(ParticleSpec::new(p.position, p.radius))?;
                    flow_ids.push(sim.particles.id[k]);
                    full_radius.push(p.radius);
                }
            }
        }
        // A clump reaches beyond the sphere it replaces (1.5 d across for the thesis's
        // particle), so it starts small enough to lie within the half-size sphere the
        // generation placed without overlaps, and grows with the spheres.
        let clump_size = match &shape {
            Some(shape) => 0.5 / (shape.bounding_radius() * shape.scale_for_volume(2.0)),
            None => 1.0,
        };
        crate::driver::set_procedure_time_step(
            &mut sim,
            config.procedure.time_step,
            config.procedure.allow_large_time_step,
            config.procedure.safety_factor,
        )?;
        let dt = sim.time_step();
        let record_seconds = dt * (config.measure.sample_every * config.measure.record_samples) as f64;
        let window_records = config.shear.min_average_time / record_seconds;
        if window_records.is_nan() || window_records < MIN_WINDOW_RECORDS as f64 {
            return Err(DemError::InvalidSetup(format!(
                "measure.sample_every × measure.record_samples = {} steps of {dt:.3e} s make one record of \
                 {record_seconds:.3e} s, so shear.min_average_time = {} s holds {window_records:.1} records; \
                 at least {MIN_WINDOW_RECORDS} are needed",
                config.measure.sample_every * config.measure.record_samples,
                config.shear.min_average_time
            )));
        }
        let max_steps = config.shear.max_time() / dt;
        if max_steps.is_nan() || max_steps > MAX_STEPS as f64 {
            return Err(DemError::InvalidSetup(format!(
                "shear.max_shear_time = {} s is {max_steps:.3e} steps of {dt:.3e} s, more than the {MAX_STEPS} \
                 one run may take (procedure.time_step too small?)",
                config.shear.max_time()
            )));
        }
        // A plate sphere may move at most a tenth of a diameter per step (a contact is not
        // resolved otherwise): the bottom plate's rim and the servo's largest speed.
        let dt_ref = dt.min(sim.critical_time_step());
        let omega = config.shear.angular_velocity;
        let limit = MAX_PLATE_STEP_OVER_D * d / dt_ref;
        if omega.abs() * ro > limit {
            return Err(DemError::OutOfRange {
                field: "shear.angular_velocity".into(),
                value: omega,
                expected: format!(
                    "|ω_z| R_o ≤ {MAX_PLATE_STEP_OVER_D} d/Δt = {limit:.6e} m/s, i.e. |ω_z| ≤ {:.6e} rad/s (the \
                     plate's rim may move at most a tenth of a diameter per step of {dt_ref:.3e} s)",
                    limit / ro
                ),
            });
        }
        let mean_radius = config.mean_radius();
        let fs = config.control.servo_coefficient;
        if fs * omega.abs() * mean_radius > limit {
            return Err(DemError::OutOfRange {
                field: "control.servo_coefficient".into(),
                value: fs,
                expected: format!(
                    "f_s |ω_z| R ≤ {MAX_PLATE_STEP_OVER_D} d/Δt = {limit:.6e} m/s, i.e. f_s ≤ {:.6e} (the top \
                     plate's largest servo speed, Eq. 3.7, may move it at most a tenth of a diameter per \
                     step of {dt_ref:.3e} s)",
                    limit / (omega.abs() * mean_radius)
                ),
            });
        }
        for (&id, &rf) in flow_ids.iter().zip(&full_radius) {
            let k = sim.index_of(id).ok_or_else(|| DemError::InvalidSetup("flowing sphere lost".into()))?;
            sim.set_radius(k, 0.5 * rf)?;
        }
        for &id in &clumps {
            sim.scale_clump(clump_index(&sim, id)?, clump_size)?;
        }
        let plate_spheres = ring.len();
        let solids_volume = flow_volume + plate_spheres as f64 * PI / 6.0 * d * d * d;
        let servo = PlateServo::new(config.control.sigma_z, area, fs, omega, mean_radius)?;
        let dmax = classes.iter().map(|k| k.diameter).fold(0.0, f64::max);
        let geometry = Geometry {
            d,
            inner_radius: ri,
            outer_radius: ro,
            mean_radius,
            area,
            dmax,
            solids_volume,
            plate_spheres,
            sign: omega.signum(),
        };
        let state = CellState {
            config,
            geometry,
            bottom,
            top,
            phase: Phase::Growth,
            phase_steps: 0,
            flow_ids,
            full_radius,
            clumps,
            clump_size,
            clump_start: clump_size,
            servo,
            shear_start_time: f64::NAN,
            grid: None,
            records: Vec::new(),
            first_shear_record: 0,
            blocks: Vec::new(),
            acc: Accumulator::default(),
            steady_start: None,
            steady_found: false,
            last_check: 0,
        };
        Ok(Self { sim, state })
    }

    pub(crate) fn growth_total(&self) -> u64 {
        self.state.config.procedure.growth_stages as u64 * self.state.config.procedure.growth_steps
    }

    pub(crate) fn growth_step(&mut self) -> Result<(), DemError> {
        let gs = self.state.config.procedure.growth_steps;
        let stages = self.state.config.procedure.growth_stages as u64;
        if self.state.phase_steps.is_multiple_of(gs) {
            let stage = self.state.phase_steps / gs + 1;
            let f = 0.5 + 0.5 * stage as f64 / stages as f64;
            for (&id, &rf) in self.state.flow_ids.iter().zip(&self.state.full_radius) {
                let k = self
                    .sim
                    .index_of(id)
                    .ok_or_else(|| DemError::InvalidSetup("flowing sphere lost".into()))?;
                self.sim.set_radius(k, if stage == stages { rf } else { f * rf })?;
            }
            if !self.state.clumps.is_empty() {
                let f0 = self.state.clump_start;
                let target =
                    if stage == stages { 1.0 } else { f0 + (1.0 - f0) * stage as f64 / stages as f64 };
                for &id in &self.state.clumps {
                    self.sim.scale_clump(clump_index(&self.sim, id)?, target / self.state.clump_size)?;
                }
                self.state.clump_size = target;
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
            for &id in &self.state.clumps {
                self.sim.set_clump_velocity(clump_index(&self.sim, id)?, [0.0; 3], [0.0; 3])?;
            }
            if self.state.phase_steps == gs * stages {
                self.check_contained()?;
                self.start_phase(Phase::Consolidation);
                if self.state.config.procedure.consolidation_steps == 0 {
                    self.start_ramp();
                }
            }
        }
        Ok(())
    }

    /// Errors when a flowing sphere has left the annulus between the plates.
    pub(crate) fn check_contained(&self) -> Result<(), DemError> {
        let g = self.state.geometry;
        let ztop = self.top_z();
        for k in 0..self.sim.particles.len() {
            if self.sim.is_free(k) {
                let x = self.sim.particles.position[k];
                let rr = (x[0] * x[0] + x[1] * x[1]).sqrt();
                let inside = x[2] > 0.5 * g.d
                    && x[2] < ztop
                    && rr < g.outer_radius
                    && (g.inner_radius == 0.0 || rr > g.inner_radius);
                if !(inside && rr.is_finite() && x[2].is_finite()) {
                    return Err(DemError::InvalidSetup(format!(
                        "sphere {} left the cell (r = {rr:.6e} m, z = {:.6e} m): lower cell.particles, raise \
                         cell.height or procedure.growth_stages",
                        self.sim.particles.id[k], x[2]
                    )));
                }
            }
        }
        Ok(())
    }
}

/// Current index of the flowing clump with id `id` (clump indices change when the engine
/// re-sorts its spheres; ids do not).
pub(crate) fn clump_index(sim: &Simulation, id: u32) -> Result<usize, DemError> {
    sim.clump_index(id).ok_or_else(|| DemError::InvalidSetup(format!("flowing clump id {id} lost")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plate_rings_follow_app_a4() {
        // App. A.4's ring (R = 30 d, t = 4 d, d = 5 mm): 4 rings; the outer one at
        // R_o − r = 0.1575 m holds ⌊π / atan(r/PL)⌋ spheres.
        let d = 0.005;
        let p = plate_ring_positions(0.14, 0.16, d);
        let r = 0.5 * d;
        let count = |rr: f64| (std::f64::consts::PI / (r / (rr * rr - r * r).sqrt()).atan()).floor() as usize;
        let expected: usize = [0.1575, 0.1525, 0.1475, 0.1425].iter().map(|&x| count(x)).sum();
        assert_eq!(p.len(), expected);
        assert_eq!(p.len(), 752);
        // Neighbours on a ring do not overlap; the outer ring touches the outer wall.
        for w in p.windows(2).take(10) {
            let dd = ((w[0][0] - w[1][0]).powi(2) + (w[0][1] - w[1][1]).powi(2)).sqrt();
            assert!(dd >= d * (1.0 - 1e-12), "{dd}");
        }
        let rmax = p.iter().map(|q| (q[0] * q[0] + q[1] * q[1]).sqrt()).fold(0.0, f64::max);
        assert!((rmax + r - 0.16).abs() < 1e-12);
        // The cylindrical cell (R_i = 0, R_o = 22 d): 22 rings, the last of radius r = two
        // spheres touching on the axis.
        let c = plate_ring_positions(0.0, 22.0 * d, d);
        let last: Vec<_> = c.iter().filter(|q| (q[0] * q[0] + q[1] * q[1]).sqrt() < d).collect();
        assert_eq!(last.len(), 2, "{last:?}");
    }

    #[test]
    fn generation_is_inside_the_annulus_without_overlap_and_repeatable() {
        let mut c = RingShearConfig::new(0.005, 0.03, 0.02, 1e5, 10.0);
        c.cell.particles = 300;
        c.cell.height = 0.04;
        let a = generate_flowing_spheres(&c).unwrap();
        assert_eq!(a.len(), 300);
        assert_eq!(a, generate_flowing_spheres(&c).unwrap());
        for (i, p) in a.iter().enumerate() {
            let rho = 0.5 * p.radius;
            let rr = (p.position[0].powi(2) + p.position[1].powi(2)).sqrt();
            assert!(rr - rho >= 0.02 - 1e-12 && rr + rho <= 0.04 + 1e-12);
            assert!(p.position[2] - rho >= 0.005 - 1e-12 && p.position[2] + rho <= 0.035 + 1e-12);
            for q in &a[i + 1..] {
                let dd: f64 = (0..3).map(|k| (p.position[k] - q.position[k]).powi(2)).sum::<f64>().sqrt();
                assert!(dd >= 0.5 * (p.radius + q.radius) - 1e-12);
            }
        }
        c.cell.seed = 2;
        assert_ne!(a, generate_flowing_spheres(&c).unwrap());
    }
}
