//! Driving the experiment: the phase sequence (growth, consolidation, ramp, shearing), the
//! servo or volume control of the top layer, and the steady-state check.

use granflow_rheology::kinetic::solid_fraction;

use crate::measure::Layers;
use crate::steady::steady_start;
use granflow_dem::error::DemError;

use super::*;

impl PlaneShearCell {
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

    /// A new experiment that starts from this cell's final state — the same packing, walls and
    /// control — at another bottom velocity, reached from the current one in
    /// `shear.increments` increments of `shear.increment_steps` steps: a stepped-velocity series,
    /// as a ring-shear test steps its speed, so that only the transient between neighbouring
    /// steady states is simulated. `config` may differ from this cell's only in the `[shear]`
    /// section (velocity, increments and run length); the records start afresh and the shearing
    /// time counts from the start of the new ramp.
    pub fn continue_with(mut self, config: PlaneShearConfig) -> Result<Self, DemError> {
        config.validate()?;
        let mut same = config.clone();
        same.shear = self.state.config.shear;
        if same != self.state.config {
            return Err(DemError::InvalidSetup(
                "a stepped point may change only the [shear] section of the previous point's config".into(),
            ));
        }
        if self.state.phase != Phase::Done {
            return Err(DemError::InvalidSetup(format!(
                "a stepped point starts from a finished point; the previous one is in phase {}",
                self.state.phase.name()
            )));
        }
        self.state.ramp_from = self.state.config.shear.bottom_velocity;
        self.state.config = config;
        self.state.records.clear();
        self.state.first_shear_record = 0;
        self.state.layers = None;
        self.state.steady_start = None;
        self.state.steady_found = false;
        self.state.last_check = 0;
        self.start_ramp();
        Ok(self)
    }

    pub(crate) fn ramp_total(&self) -> u64 {
        self.state.config.shear.increments as u64 * self.state.config.shear.increment_steps
    }

    /// Records at the full velocity needed for a time `t` (s).
    pub(crate) fn records_for(&self, t: f64) -> usize {
        self.schedule().records_for(self.sim.time_step(), t)
    }

    /// The cell's step plan (growth, consolidation, ramp, least shearing time).
    pub(crate) fn schedule(&self) -> crate::driver::ShearSchedule {
        let c = &self.state.config;
        crate::driver::ShearSchedule {
            before_ramp: self.growth_total() + c.procedure.consolidation_steps,
            ramp: self.ramp_total(),
            record_steps: self.record_steps(),
            min_shear_time: c.shear.min_shear_time,
        }
    }

    /// Where the run stands (for progress bars).
    pub fn progress(&self) -> Progress {
        self.schedule().progress(&self.sim, self.state.phase, self.shear_time())
    }

    /// Time since the start of shearing; before it, counted back from the planned start.
    pub(crate) fn shear_time(&self) -> f64 {
        self.schedule().shear_time(&self.sim, self.state.shear_start_time)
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

    pub(crate) fn set_bottom(&mut self, v: f64) -> Result<(), DemError> {
        self.sim.set_group_velocity(self.state.bottom, [v, 0.0, 0.0], [0.0; 3])
    }

    pub(crate) fn top_z(&self) -> f64 {
        self.sim.groups()[self.state.top as usize].center[2]
    }

    pub(crate) fn step_once(&mut self) -> Result<(), DemError> {
        match self.state.phase {
            Phase::Growth => self.growth_step(),
            Phase::Consolidation | Phase::Ramp | Phase::Shearing => self.controlled_step(),
            Phase::Done | Phase::Settling | Phase::Flowing => Ok(()),
        }
    }

    pub(crate) fn start_phase(&mut self, phase: Phase) {
        self.state.phase = phase;
        self.state.phase_steps = 0;
        self.state.acc = Accumulator::default();
    }

    pub(crate) fn start_ramp(&mut self) {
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

    pub(crate) fn start_shearing(&mut self) -> Result<(), DemError> {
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

    pub(crate) fn controlled_step(&mut self) -> Result<(), DemError> {
        let shear = self.state.config.shear;
        let v = shear.bottom_velocity;
        let phase = self.state.phase;
        let bottom_v = match phase {
            Phase::Ramp => {
                let k = self.state.phase_steps / shear.increment_steps + 1;
                let v0 = self.state.ramp_from;
                v0 + (v - v0) * k as f64 / shear.increments as f64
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
            self.take_sample(bottom_v)?;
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

    pub(crate) fn shear_records(&self) -> &[Record] {
        &self.state.records[self.state.first_shear_record..]
    }

    pub(crate) fn max_records(&self) -> usize {
        let s = &self.state.config.shear;
        self.records_for(s.max_shear_time.unwrap_or(4.0 * s.min_shear_time))
    }

    /// Ends the run when the minimum shearing time is done and a steady window is found.
    pub(crate) fn check_finished(&mut self) {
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
    pub(crate) fn window(&self) -> &[Record] {
        let recs = self.shear_records();
        let s = self.state.steady_start.unwrap_or(recs.len() / 2).min(recs.len());
        &recs[s..]
    }
}
