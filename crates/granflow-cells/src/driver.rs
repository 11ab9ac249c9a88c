//! The sequence every experiment follows, and the loop that drives it.
//!
//! Every cell of thesis Ch. 3 runs the same procedure (Sec. 3.2.2, App. A.1–A.4): generate a
//! loose packing and grow it, consolidate it under the prescribed stress, ramp the driving
//! boundary up to its velocity, shear (or flow) until a measured steady state, then summarise
//! the steady window. A cell implements [`Experiment`] (its own physics in each phase); [`run`]
//! drives any of them in chunks of steps, reports [`Progress`] and hands the cell to a
//! checkpoint callback at a fixed cadence, so that long runs never lose finished work. The
//! library does no I/O: the callbacks (the command-line tool's progress bar and atomic file
//! writes, or the Python package's) do.

use serde::{Deserialize, Serialize};

use granflow_dem::error::DemError;

/// Phase of an experiment.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Phase {
    /// Random generation at half size and growth (App. A.1 `ini rad mult 2`).
    Growth,
    /// Consolidation under the prescribed stress.
    Consolidation,
    /// The driving boundary's velocity raised in increments.
    Ramp,
    /// Full driving velocity, until a steady state is measured.
    Shearing,
    /// Steady state measured (or the longest run time reached).
    Done,
    /// Settling at rest under gravity (the inclined chute, before the flow starts).
    Settling,
    /// Flowing down the incline, until a measured steady state (the inclined chute).
    Flowing,
}

impl Phase {
    /// Name as in the configs and the CSV files.
    pub fn name(&self) -> &'static str {
        match self {
            Phase::Growth => "growth",
            Phase::Consolidation => "consolidation",
            Phase::Ramp => "ramp",
            Phase::Shearing => "shearing",
            Phase::Done => "done",
            Phase::Settling => "settling",
            Phase::Flowing => "flowing",
        }
    }
}

/// Sets a cell's time step from its `[procedure]` keys: an explicit `procedure.time_step`
/// (checked against the critical step unless `allow_large_time_step`,
/// [`granflow_dem::Simulation::set_explicit_time_step`]) or `procedure.safety_factor` times the
/// critical step.
pub fn set_procedure_time_step(
    sim: &mut granflow_dem::Simulation,
    time_step: Option<f64>,
    allow_large_time_step: bool,
    safety_factor: f64,
) -> Result<(), DemError> {
    match time_step {
        Some(dt) => sim.set_explicit_time_step(
            dt,
            allow_large_time_step,
            "procedure.time_step",
            "procedure.safety_factor",
        ),
        None => sim.set_time_step_from_safety_factor(safety_factor).map(|_| ()),
    }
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

/// A numerical experiment on the engine that [`run`] can drive.
pub trait Experiment: Sized {
    /// The steady-state summary.
    type Summary;
    /// Where the run stands.
    fn progress(&self) -> Progress;
    /// True once the steady state is measured (or the run's time limit reached).
    fn is_finished(&self) -> bool;
    /// Advances at most `max_steps` engine steps (fewer when the experiment finishes).
    fn advance(&mut self, max_steps: u64) -> Result<(), DemError>;
    /// The steady-state summary (an error before there are records to average).
    fn summary(&self) -> Result<Self::Summary, DemError>;
    /// The whole experiment (engine, controllers, records) as bytes, with an opaque caller blob.
    fn to_checkpoint(&self, extra: &[u8]) -> Result<Vec<u8>, DemError>;
    /// Restores an experiment and the caller blob from [`Experiment::to_checkpoint`] bytes.
    fn from_checkpoint(bytes: &[u8]) -> Result<(Self, Vec<u8>), DemError>;
}

/// Implements [`Experiment`] for a cell by its inherent methods of the same names and
/// signatures (`progress`, `is_finished`, `advance`, `summary`, `to_checkpoint`,
/// `from_checkpoint`), so that the cell's own API and the trait stay one.
macro_rules! experiment_by_inherent_methods {
    ($cell:ident, $summary:ty) => {
        impl $crate::driver::Experiment for $cell {
            type Summary = $summary;

            fn progress(&self) -> $crate::driver::Progress {
                $cell::progress(self)
            }

            fn is_finished(&self) -> bool {
                $cell::is_finished(self)
            }

            fn advance(&mut self, max_steps: u64) -> Result<(), DemError> {
                $cell::advance(self, max_steps)
            }

            fn summary(&self) -> Result<$summary, DemError> {
                $cell::summary(self)
            }

            fn to_checkpoint(&self, extra: &[u8]) -> Result<Vec<u8>, DemError> {
                $cell::to_checkpoint(self, extra)
            }

            fn from_checkpoint(bytes: &[u8]) -> Result<(Self, Vec<u8>), DemError> {
                $cell::from_checkpoint(bytes)
            }
        }
    };
}
pub(crate) use experiment_by_inherent_methods;

/// A cell's checkpoint: the engine's bytes (`granflow_dem::checkpoint`, CRC-checked) carrying
/// the cell's own `state` and the caller's opaque `extra` blob (postcard).
pub(crate) fn cell_to_checkpoint<S: Serialize>(
    sim: &granflow_dem::Simulation,
    state: &S,
    extra: &[u8],
) -> Result<Vec<u8>, DemError> {
    let blob = postcard::to_allocvec(&(state, extra)).map_err(|e| DemError::Checkpoint(e.to_string()))?;
    granflow_dem::checkpoint::to_bytes(sim, &blob)
}

/// Reads [`cell_to_checkpoint`] bytes back: the engine, the cell's state and the caller blob;
/// `cell` names the cell in the error of a state that does not decode.
pub(crate) fn cell_from_checkpoint<S: serde::de::DeserializeOwned>(
    bytes: &[u8],
    cell: &str,
) -> Result<(granflow_dem::Simulation, S, Vec<u8>), DemError> {
    let (sim, blob) = granflow_dem::checkpoint::from_bytes(bytes)?;
    let (state, extra): (S, Vec<u8>) =
        postcard::from_bytes(&blob).map_err(|e| DemError::Checkpoint(format!("{cell} state: {e}")))?;
    Ok((sim, state, extra))
}

/// The step plan of a shear cell (Sec. 3.2.2): growth and consolidation, the ramp of the
/// driving boundary, then shearing for at least `min_shear_time`, measured in records of
/// `record_steps` steps.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ShearSchedule {
    /// Steps of growth and consolidation.
    pub(crate) before_ramp: u64,
    /// Steps of the ramp.
    pub(crate) ramp: u64,
    /// Steps of one record.
    pub(crate) record_steps: u64,
    /// Least shearing time, s.
    pub(crate) min_shear_time: f64,
}

impl ShearSchedule {
    /// Records needed for a time `t` (s) at time step `dt`.
    pub(crate) fn records_for(&self, dt: f64, t: f64) -> usize {
        (t / (dt * self.record_steps as f64)).ceil() as usize
    }

    /// Where a run in `phase` at the engine's step and time stands; `shear_time` as
    /// [`ShearSchedule::shear_time`] gives it.
    pub(crate) fn progress(&self, sim: &granflow_dem::Simulation, phase: Phase, shear_time: f64) -> Progress {
        let min_steps = self.records_for(sim.time_step(), self.min_shear_time) as u64 * self.record_steps;
        let step = sim.step_count();
        let est = if phase == Phase::Done {
            step
        } else {
            (self.before_ramp + self.ramp + min_steps).max(step + self.record_steps)
        };
        Progress { phase, step, estimated_total_steps: est, shear_time }
    }

    /// Time since `start` (the start of shearing or of the ramp, as the cell counts it; NaN
    /// before it), or before it, counted back from the planned end of consolidation.
    pub(crate) fn shear_time(&self, sim: &granflow_dem::Simulation, start: f64) -> f64 {
        if start.is_nan() {
            sim.time() - self.before_ramp as f64 * sim.time_step()
        } else {
            sim.time() - start
        }
    }
}

/// How [`run`] drives an experiment.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DriverOptions {
    /// Steps per call of [`Experiment::advance`] (progress is reported after each), ≥ 1.
    pub chunk_steps: u64,
    /// Steps between checkpoint callbacks (0 = none during the run; the caller saves the end).
    pub checkpoint_every: u64,
}

impl Default for DriverOptions {
    fn default() -> Self {
        Self { chunk_steps: 1000, checkpoint_every: 50_000 }
    }
}

/// Drives `cell` to its end: advances it in chunks of `options.chunk_steps`, calls
/// `on_progress` after each chunk and `on_checkpoint` whenever `options.checkpoint_every` steps
/// have passed since the last one (counted from the step the run started or resumed at).
/// Returns when the cell is finished; the caller then takes the summary and saves the final
/// state. Errors of the cell or of a callback end the run with the last checkpoint intact.
pub fn run<X: Experiment, E: From<DemError>>(
    cell: &mut X,
    options: &DriverOptions,
    mut on_progress: impl FnMut(&Progress),
    mut on_checkpoint: impl FnMut(&X) -> Result<(), E>,
) -> Result<(), E> {
    let chunk = options.chunk_steps.max(1);
    let mut last_checkpoint = cell.progress().step;
    while !cell.is_finished() {
        cell.advance(chunk)?;
        let p = cell.progress();
        on_progress(&p);
        if options.checkpoint_every > 0 && p.step >= last_checkpoint + options.checkpoint_every {
            last_checkpoint = p.step;
            on_checkpoint(cell)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A counter that finishes after `end` steps.
    struct Counter {
        step: u64,
        end: u64,
    }

    impl Experiment for Counter {
        type Summary = u64;
        fn progress(&self) -> Progress {
            let phase = if self.step >= self.end { Phase::Done } else { Phase::Shearing };
            Progress { phase, step: self.step, estimated_total_steps: self.end, shear_time: 0.0 }
        }
        fn is_finished(&self) -> bool {
            self.step >= self.end
        }
        fn advance(&mut self, max_steps: u64) -> Result<(), DemError> {
            self.step = (self.step + max_steps).min(self.end);
            Ok(())
        }
        fn summary(&self) -> Result<u64, DemError> {
            Ok(self.step)
        }
        fn to_checkpoint(&self, extra: &[u8]) -> Result<Vec<u8>, DemError> {
            let mut b = self.step.to_le_bytes().to_vec();
            b.extend_from_slice(extra);
            Ok(b)
        }
        fn from_checkpoint(bytes: &[u8]) -> Result<(Self, Vec<u8>), DemError> {
            let step = u64::from_le_bytes(bytes[..8].try_into().expect("8 bytes"));
            Ok((Self { step, end: 10_000 }, bytes[8..].to_vec()))
        }
    }

    #[test]
    fn checkpoints_at_the_cadence_from_the_start_step_and_stops_at_the_end() {
        let mut c = Counter { step: 500, end: 10_000 };
        let opts = DriverOptions { chunk_steps: 1000, checkpoint_every: 3000 };
        let (mut reports, mut saved) = (0, Vec::new());
        run::<_, DemError>(
            &mut c,
            &opts,
            |_| reports += 1,
            |c: &Counter| {
                saved.push(c.step);
                Ok(())
            },
        )
        .unwrap();
        assert_eq!(c.summary().unwrap(), 10_000);
        assert_eq!(reports, 10);
        assert_eq!(saved, vec![3500, 6500, 9500]);
        let (r, extra) = Counter::from_checkpoint(&c.to_checkpoint(b"x").unwrap()).unwrap();
        assert_eq!((r.step, extra), (10_000, b"x".to_vec()));
    }

    #[test]
    fn a_failing_checkpoint_ends_the_run_with_its_error() {
        let mut c = Counter { step: 0, end: 10_000 };
        let opts = DriverOptions { chunk_steps: 1000, checkpoint_every: 2000 };
        let r = run(&mut c, &opts, |_| {}, |_: &Counter| Err(DemError::Checkpoint("disk full".into())));
        assert!(r.unwrap_err().to_string().contains("disk full"));
        assert_eq!(c.step, 2000);
    }
}
