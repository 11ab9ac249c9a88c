//! Building the cell (App. A.1): boundary layers, random generation at half size, growth to
//! full size.

use serde::{Deserialize, Serialize};

use crate::servo::StressServo;
use granflow_dem::contact::ContactModel;
use granflow_dem::domain::Domain;
use granflow_dem::error::DemError;
use granflow_dem::group::Motion;
use granflow_dem::insertion::{SizeClass, random_packing};
use granflow_dem::material::effective_moduli;
use granflow_dem::particles::ParticleSpec;
use granflow_dem::sim::{SimConfig, Simulation};

use super::*;

/// Geometry derived from the config.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct Geometry {
    pub(crate) d: f64,
    pub(crate) area: f64,
    pub(crate) dmax: f64,
    /// V_s of App. A.1 `Void_R`: flowing spheres + one boundary layer, m³.
    pub(crate) solids_volume: f64,
    pub(crate) sign: f64,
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
        crate::driver::set_procedure_time_step(
            &mut sim,
            config.procedure.time_step,
            config.procedure.allow_large_time_step,
            config.procedure.safety_factor,
        )?;
        // Every loop over time has an end the config cannot remove: the averaging window must
        // hold enough records for the block-averaged errors, and the run a bounded number of
        // steps (a huge sample_every or a tiny time step would otherwise run for ever).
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
        // The bottom layer may move at most a tenth of a diameter per step (a contact is not
        // resolved otherwise; a 1e308 m/s wall never acted at all). The spheres are still at
        // full size here, so the critical step is that of the grown packing; with a time step
        // above it (`allow_large_time_step`, the contacts knowingly unresolved) the bound uses
        // the critical step instead, so that it stays a bound on the velocity.
        let v = config.shear.bottom_velocity;
        let dt_ref = dt.min(sim.critical_time_step());
        if v.abs() * dt_ref > MAX_BOTTOM_STEP_OVER_D * d {
            return Err(DemError::OutOfRange {
                field: "shear.bottom_velocity".into(),
                value: v,
                expected: format!(
                    "|v| ≤ {MAX_BOTTOM_STEP_OVER_D} d/Δt = {:.6e} m/s (at most a tenth of a diameter per \
                     step of {dt_ref:.3e} s, the time step or the critical one if smaller: the most a \
                     contact can be resolved with)",
                    MAX_BOTTOM_STEP_OVER_D * d / dt_ref
                ),
            });
        }
        let max_time = config.shear.max_shear_time.unwrap_or(4.0 * config.shear.min_shear_time);
        let max_steps = max_time / dt;
        if max_steps.is_nan() || max_steps > MAX_SHEAR_STEPS as f64 {
            return Err(DemError::InvalidSetup(format!(
                "shear.max_shear_time = {max_time} s is {max_steps:.3e} steps of {dt:.3e} s, more than the \
                 {MAX_SHEAR_STEPS} one run may take (procedure.time_step too small?)"
            )));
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
            ramp_from: 0.0,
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

    pub(crate) fn check_contained(&self) -> Result<(), DemError> {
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
}
