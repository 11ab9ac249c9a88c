//! Newton's method with a backtracking line search on ‖E‖₂ that rejects unphysical iterates, and
//! natural-parameter continuation when a direct solve fails.
//!
//! One Newton step solves J δ = −E with the exact Jacobian (dual numbers, see the residual module) by a
//! sparse LU of the augmented banded system; the step is first shortened so that every v_s stays
//! in (0, v_s^m) and every T̂ stays positive (at most 90 % of the way to the bound), then halved
//! until the trial point is admissible (every node's state exists: v_s, T̂, γ̇d > 0 for the
//! stress-coefficient model, a root F1 of Eq. 6.16) and ‖E‖₂ decreases by the Armijo factor
//! (1 − 10⁻⁴ α). This replaces App. B's fixed step factor α = 0.05.
//!
//! How a solve ended is an [`Outcome`], not an error.

use serde::Serialize;

use crate::error::Result;
use crate::linear::SparseLu;
use crate::residual::{Discretisation, Evaluation, RootMode};

/// How a Newton solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Outcome {
    /// max |E| < tolerance.
    Converged,
    /// The iteration limit was reached first.
    MaxIterations,
    /// No admissible step decreased ‖E‖₂ (or the Jacobian was singular).
    LineSearchFailed,
}

impl Outcome {
    /// Kebab-case name used in output.
    pub fn as_str(&self) -> &'static str {
        match self {
            Outcome::Converged => "converged",
            Outcome::MaxIterations => "max-iterations",
            Outcome::LineSearchFailed => "line-search-failed",
        }
    }
}

/// Solver settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolverOptions {
    /// R1: convergence when max |E| < tolerance (Eq. 6.29a, App. B row scaling), > 0; default 1e-10.
    pub tolerance: f64,
    /// Newton iterations allowed per solve (each continuation step is one solve), ≥ 1; default 100.
    pub max_iterations: usize,
    /// Whether to fall back to continuation when the direct solve fails; default true.
    pub continuation: bool,
    /// Smallest line-search step factor before giving up, in (0, 1); default 1e-6.
    pub min_step: f64,
    /// Most continuation steps per continuation parameter, ≥ 1; default 60.
    pub max_continuation_steps: usize,
}

impl Default for SolverOptions {
    fn default() -> Self {
        Self {
            tolerance: 1e-10,
            max_iterations: 100,
            continuation: true,
            min_step: 1e-6,
            max_continuation_steps: 60,
        }
    }
}

/// One Newton run.
#[derive(Clone, Debug)]
pub(crate) struct NewtonRun {
    /// Last accepted iterate (App. B layout).
    pub x: Vec<f64>,
    /// Evaluation at `x` (with local Jacobian).
    pub ev: Evaluation,
    /// How it ended.
    pub outcome: Outcome,
    /// Newton steps taken.
    pub iterations: usize,
    /// (max |E|, R2) before each step and at the end.
    pub history: Vec<(f64, f64)>,
    /// Why it stopped, when it did not converge.
    pub message: Option<String>,
}

/// Newton's method from `x0` (which must be admissible).
pub(crate) fn newton(
    disc: &Discretisation,
    lu: &mut SparseLu,
    x0: Vec<f64>,
    hints: &[Option<f64>],
    options: &SolverOptions,
    mode: RootMode,
) -> Result<NewtonRun> {
    let (n, nf, s) = (disc.n, disc.fields, disc.stride());
    let vm = disc.problem.model.max_solid_fraction();
    let mut x = x0;
    let mut ev = disc.evaluate(&x, hints, true, mode)?;
    let mut history = Vec::new();
    let mut values = Vec::new();
    let mut rhs = vec![0.0; s * n];
    let mut dx = vec![0.0; nf * n];
    let mut iterations = 0;
    loop {
        let rmax = ev.max_abs();
        history.push((rmax, disc.scaled_residual(&ev)));
        if rmax < options.tolerance {
            return Ok(NewtonRun { x, ev, outcome: Outcome::Converged, iterations, history, message: None });
        }
        if iterations >= options.max_iterations {
            let message = Some(format!("{iterations} Newton iterations, max|E| = {rmax:.3e}"));
            return Ok(NewtonRun { x, ev, outcome: Outcome::MaxIterations, iterations, history, message });
        }
        disc.augmented_values(&ev, &mut values);
        let step = lu.factorize(&values).and_then(|_| {
            for i in 0..n {
                for r in 0..nf {
                    rhs[s * i + r] = -ev.residual[nf * i + r];
                }
                rhs[s * i + nf] = 0.0;
            }
            lu.solve(&mut rhs)
        });
        if let Err(e) = step {
            let message = Some(format!("at iteration {iterations}: {e}"));
            return Ok(NewtonRun { x, ev, outcome: Outcome::LineSearchFailed, iterations, history, message });
        }
        for j in 0..n {
            for f in 0..nf {
                dx[f * n + j] = rhs[s * j + f];
            }
        }
        // Fraction to the boundary: v_s in (0, v_s^m), T̂ > 0.
        let mut alpha: f64 = 1.0;
        for j in 0..n {
            let (v, dv) = (x[j], dx[j]);
            if dv < 0.0 {
                alpha = alpha.min(0.9 * v / -dv);
            } else if dv > 0.0 {
                alpha = alpha.min(0.9 * (vm - v) / dv);
            }
            if nf == 3 {
                let (t, dt) = (x[2 * n + j], dx[2 * n + j]);
                if dt < 0.0 {
                    alpha = alpha.min(0.9 * t / -dt);
                }
            }
        }
        let norm = ev.norm();
        let mut accepted = None;
        let mut last_reason = String::new();
        while alpha >= options.min_step {
            let trial: Vec<f64> = x.iter().zip(&dx).map(|(a, b)| a + alpha * b).collect();
            // Trial points carry the Jacobian: with the chain-rule lift of the node closures it costs
            // little more than the values, and the accepted trial needs it.
            match disc.evaluate(&trial, &ev.f1, true, mode) {
                Ok(t) if t.norm() <= (1.0 - 1e-4 * alpha) * norm => {
                    accepted = Some((trial, t));
                    break;
                }
                Ok(t) => last_reason = format!("‖E‖ {:.3e} ≥ {:.3e}", t.norm(), norm),
                Err(e) => last_reason = e.to_string(),
            }
            alpha *= 0.5;
        }
        iterations += 1;
        match accepted {
            Some((xt, et)) => {
                x = xt;
                ev = et;
            }
            None => {
                let floor = disc.roundoff_floor(&ev, &x);
                let hint = if rmax < 100.0 * floor {
                    format!(
                        "; max|E| is at the round-off floor of the rows (≈ {floor:.1e}): the tolerance {:.1e} is \
                         not attainable in double precision at this N, loosen solver.tolerance",
                        options.tolerance
                    )
                } else {
                    String::new()
                };
                let message = Some(format!(
                    "at iteration {iterations} no step down to {:.1e} of the Newton step was admissible and \
                     decreased ‖E‖₂ (max|E| = {rmax:.3e}; last trial: {last_reason}){hint}",
                    options.min_step
                ));
                return Ok(NewtonRun {
                    x,
                    ev,
                    outcome: Outcome::LineSearchFailed,
                    iterations,
                    history,
                    message,
                });
            }
        }
    }
}
