//! Driving the experiment: the phase sequence (growth, consolidation, ramp, shearing), the
//! servo of the top plate (Eq. 3.7), the bottom plate's rotation and the steady-state check.

use crate::steady::steady_start;
use granflow_dem::error::DemError;

use super::*;

impl RingShearCell {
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

    /// Time since the start of the ramp; before it, counted back from the planned start.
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

    /// Height of the top plate's sphere centres, m.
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
        self.start_phase(Phase::Ramp);
    }

    pub(crate) fn start_shearing(&mut self) -> Result<(), DemError> {
        let g = self.state.geometry;
        let ex = self.state.config.measure.exclude_layers;
        let free = self.top_z() - 0.5 * g.d - g.d;
        let count = (free / g.dmax).floor().max(0.0) as usize;
        if count < 2 * ex + 2 {
            return Err(DemError::InvalidSetup(format!(
                "the sheared gap holds {count} layers of d_max; measure.exclude_layers = {ex} leaves fewer than \
                 2 central layers for the profile shear rate (raise cell.particles)"
            )));
        }
        self.state.grid = Some(Grid {
            inner_radius: g.inner_radius,
            outer_radius: g.outer_radius,
            radial_bins: self.state.config.radial_bins(),
            base: g.d,
            thickness: g.dmax,
            layers: count,
        });
        self.start_phase(Phase::Shearing);
        self.state.first_shear_record = self.state.records.len();
        Ok(())
    }

    /// The bottom plate's angular velocity in the current phase, rad/s.
    pub(crate) fn bottom_omega(&self) -> f64 {
        let shear = self.state.config.shear;
        match self.state.phase {
            Phase::Ramp => {
                let k = self.state.phase_steps / shear.increment_steps + 1;
                shear.angular_velocity * k as f64 / shear.increments as f64
            }
            Phase::Shearing | Phase::Done => shear.angular_velocity,
            _ => 0.0,
        }
    }

    pub(crate) fn controlled_step(&mut self) -> Result<(), DemError> {
        let omega = self.bottom_omega();
        self.sim.set_group_velocity(self.state.bottom, [0.0; 3], [0.0, 0.0, omega])?;
        self.state.servo.before_step(&mut self.sim, self.state.top)?;
        self.sim.step()?;
        self.state.phase_steps += 1;
        if self.state.phase_steps.is_multiple_of(self.state.config.measure.sample_every) {
            self.take_sample(omega)?;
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
        self.records_for(self.state.config.shear.max_time())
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
            col(|o| o.void_ratio),
            col(|o| o.sigma_z),
            col(|o| o.tau_xz),
            col(|o| o.tau_xz_bottom),
            col(|o| o.flow_angular_velocity),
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

    /// Index (among the shearing records) of the averaging window's first record.
    pub(crate) fn window_start(&self) -> usize {
        self.shear_records().len() - self.window().len()
    }
}
