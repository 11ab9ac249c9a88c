//! The top-level solve: initial guess, Newton, continuation when the direct solve fails,
//! verification of the F1 branch with the rheology crate's scan, R1 and R2.

use crate::error::{InclineError, Result};
use crate::guess::{GuessProfile, automatic_guess};
use crate::linear::SparseLu;
use crate::problem::InclineProblem;
use crate::profile::Profile;
use crate::residual::{Discretisation, RootMode};
use crate::solver::{NewtonRun, Outcome, SolverOptions, newton};

/// What a solve reports.
#[derive(Clone, Debug, PartialEq)]
pub struct SolveReport {
    /// How the (last) Newton solve ended.
    pub outcome: Outcome,
    /// Newton iterations, all solves together (continuation steps included).
    pub iterations: usize,
    /// R1 = max |E| at the last iterate (Eq. 6.29a, App. B's row scaling).
    pub residual_max: f64,
    /// R2 = √Σ(E_m/A_m)² at the last iterate (Eq. 6.29b).
    pub residual_scaled: f64,
    /// (R1, R2) before each Newton step of the last solve and at its end.
    pub history: Vec<(f64, f64)>,
    /// Continuation steps taken (0 for a direct solve).
    pub continuation_steps: usize,
    /// The parameter continued in, when continuation was used.
    pub continuation_parameter: Option<&'static str>,
    /// Whether the initial guess was the automatic one.
    pub automatic_guess: bool,
    /// Nodes where the restriction dû/dZ ≥ 0 replaced the x-momentum row at the last iterate.
    pub restricted_nodes: Vec<usize>,
    /// Why it did not converge, when it did not.
    pub message: Option<String>,
}

impl SolveReport {
    /// Whether the solve converged to the tolerance.
    pub fn converged(&self) -> bool {
        self.outcome == Outcome::Converged
    }

    /// R2 at the first iterate of the last solve whose R1 fell below `r1` (the thesis stops at
    /// R1 < 0.01 or 0.001 and prints R2 there, Tables 6.4–6.6); `None` if none did.
    pub fn scaled_residual_when_max_below(&self, r1: f64) -> Option<f64> {
        self.history.iter().find(|(a, _)| *a < r1).map(|(_, b)| *b)
    }
}

/// The result of a solve: a report and the last iterate, which is a solution only when the report
/// says converged ([`SolveResult::profile`] refuses otherwise).
#[derive(Clone, Debug)]
pub struct SolveResult {
    /// The problem solved.
    pub problem: InclineProblem,
    /// Report.
    pub report: SolveReport,
    /// Last iterate in App. B's layout: v_s at every node, then û, then T̂ (μ(I): no T̂).
    pub state: Vec<f64>,
}

impl SolveResult {
    /// The converged profile; an error naming the outcome if the solve did not converge.
    pub fn profile(&self) -> Result<Profile> {
        if !self.report.converged() {
            return Err(InclineError::NoSteadyFlow {
                reason: format!(
                    "the solve ended with `{}` (max|E| = {:.3e}): {}",
                    self.report.outcome.as_str(),
                    self.report.residual_max,
                    self.report.message.as_deref().unwrap_or("no message")
                ),
            });
        }
        Profile::from_state(&self.problem, &self.state)
    }

    /// The last iterate as a profile, converged or not (for diagnostics only).
    pub fn last_iterate_profile(&self) -> Result<Profile> {
        Profile::from_state(&self.problem, &self.state)
    }
}

/// A parameter that continuation may march in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ContinuationParameter {
    /// The specularity coefficient φ, from a rough base (large φ, small slip) down.
    Specularity,
    /// h = H/d at fixed N, from a thinner layer.
    DepthRatio,
    /// The inclination θ, from a nearby angle.
    Angle,
}

impl ContinuationParameter {
    /// Name used in reports and configs.
    pub fn name(&self) -> &'static str {
        match self {
            ContinuationParameter::Specularity => "specularity",
            ContinuationParameter::DepthRatio => "depth_ratio",
            ContinuationParameter::Angle => "angle",
        }
    }

    fn get(&self, p: &InclineProblem) -> f64 {
        match self {
            ContinuationParameter::Specularity => p.boundary.specularity,
            ContinuationParameter::DepthRatio => p.geometry.depth_ratio,
            ContinuationParameter::Angle => p.geometry.inclination,
        }
    }

    fn set(&self, p: &InclineProblem, value: f64) -> InclineProblem {
        let mut q = *p;
        match self {
            ContinuationParameter::Specularity => q.boundary.specularity = value,
            ContinuationParameter::DepthRatio => q.geometry.depth_ratio = value,
            ContinuationParameter::Angle => q.geometry.inclination = value,
        }
        q
    }

    /// Start values to try, nearest first.
    fn starts(&self, p: &InclineProblem) -> Vec<f64> {
        let x = self.get(p);
        match self {
            ContinuationParameter::Specularity => {
                [0.25, 0.5, std::f64::consts::FRAC_PI_4, 1.0].into_iter().filter(|&s| s > x).collect()
            }
            ContinuationParameter::DepthRatio => [0.5, 0.25, 0.125].iter().map(|f| f * x).collect(),
            ContinuationParameter::Angle => {
                let d = 1f64.to_radians();
                [-d, d, -2.0 * d, 2.0 * d, -4.0 * d, 4.0 * d]
                    .iter()
                    .map(|dd| x + dd)
                    .filter(|&t| t > 0.0 && t < std::f64::consts::FRAC_PI_2)
                    .collect()
            }
        }
    }
}

/// Outcome of a continuation attempt: the final run on the target problem, steps, iterations.
struct Continued {
    run: NewtonRun,
    steps: usize,
    iterations: usize,
    parameter: ContinuationParameter,
}

/// Natural-parameter continuation from a start value at which the direct solve converges to the
/// target value, with a secant predictor and adaptive steps (halved on failure, doubled on
/// success, at least 1/256 of the range).
fn continuation(
    problem: &InclineProblem,
    lu: &mut SparseLu,
    options: &SolverOptions,
    parameter: ContinuationParameter,
) -> Option<Continued> {
    let target = parameter.get(problem);
    let mut iterations = 0;
    let mut steps = 0;
    // A converged start.
    let mut start = None;
    for value in parameter.starts(problem) {
        let q = parameter.set(problem, value);
        let Ok(disc) = Discretisation::new(&q) else { continue };
        let Ok((x0, hints)) = automatic_guess(&disc) else { continue };
        let Ok(r) = newton(&disc, lu, x0, &hints, options, RootMode::Hinted) else { continue };
        iterations += r.iterations;
        if r.outcome == Outcome::Converged {
            start = Some((value, r));
            break;
        }
    }
    let (mut s_value, mut current) = start?;
    let mut previous: Option<(f64, Vec<f64>)> = None;
    let range = target - s_value;
    let mut ds = 0.25 * range;
    while steps < options.max_continuation_steps {
        if (target - s_value).abs() <= 1e-15 * target.abs().max(1.0) {
            return Some(Continued { run: current, steps, iterations, parameter });
        }
        if ds.abs() > (target - s_value).abs() {
            ds = target - s_value;
        }
        let next = s_value + ds;
        let q = parameter.set(problem, next);
        let disc = Discretisation::new(&q).ok()?;
        // Secant predictor when two converged points are known, else the last solution.
        let predicted: Vec<f64> = match &previous {
            Some((sp, xp)) if (s_value - sp).abs() > 0.0 => {
                let w = ds / (s_value - sp);
                current.x.iter().zip(xp).map(|(c, p)| c + w * (c - p)).collect()
            }
            _ => current.x.clone(),
        };
        steps += 1;
        let mut attempt = newton(&disc, lu, predicted, &current.ev.f1, options, RootMode::Hinted).ok();
        if attempt.as_ref().is_none_or(|r| r.outcome != Outcome::Converged) {
            attempt = newton(&disc, lu, current.x.clone(), &current.ev.f1, options, RootMode::Hinted).ok();
        }
        match attempt {
            Some(r) if r.outcome == Outcome::Converged => {
                iterations += r.iterations;
                previous = Some((s_value, std::mem::take(&mut current.x)));
                s_value = next;
                current = r;
                ds *= 2.0;
            }
            other => {
                iterations += other.map_or(0, |r| r.iterations);
                ds *= 0.5;
                if ds.abs() < range.abs() / 256.0 {
                    return None;
                }
            }
        }
    }
    None
}

/// Solves the problem from the automatic initial guess or from `guess`.
pub fn solve(
    problem: &InclineProblem,
    options: &SolverOptions,
    guess: Option<&GuessProfile>,
) -> Result<SolveResult> {
    // The rows are scaled to O(1) at the automatic guess (App. B), so a tolerance above 1e-3
    // would call an unconverged iterate converged (1e308 once reported "converged in 0
    // iterations" at R1 = 73).
    crate::error::check_range("solver.tolerance", options.tolerance, (0.0, 1e-3), (false, true), "")?;
    crate::error::check_range(
        "solver.max_iterations",
        options.max_iterations as f64,
        (1.0, 10_000.0),
        (true, true),
        "",
    )?;
    crate::error::check_range("solver.min_step", options.min_step, (0.0, 1.0), (false, false), "")?;
    let disc = Discretisation::new(problem)?;
    let mut lu = SparseLu::new(disc.stride() * disc.n, &disc.augmented_pattern())?;
    let start = match guess {
        Some(g) => Ok((g.on_nodes(&disc)?, vec![None; disc.n])),
        None => automatic_guess(&disc),
    };
    // The direct solve; its error (an inadmissible guess, no local state) is kept for the report.
    let direct = start.and_then(|(x0, hints)| newton(&disc, &mut lu, x0, &hints, options, RootMode::Hinted));
    let mut iterations = direct.as_ref().map_or(0, |r| r.iterations);
    let mut continuation_steps = 0;
    let mut continuation_parameter = None;
    let mut result = match direct {
        Ok(r) if r.outcome == Outcome::Converged || !options.continuation => r,
        Err(e) if !options.continuation => return Err(e),
        direct => {
            let mut found = None;
            for parameter in [
                ContinuationParameter::Specularity,
                ContinuationParameter::DepthRatio,
                ContinuationParameter::Angle,
            ] {
                if matches!(problem.model, crate::FlowModel::MuI(_))
                    && parameter == ContinuationParameter::Specularity
                {
                    continue;
                }
                if let Some(c) = continuation(problem, &mut lu, options, parameter) {
                    found = Some(c);
                    break;
                }
            }
            match (found, direct) {
                (Some(c), d) => {
                    iterations += c.iterations;
                    continuation_steps = c.steps;
                    continuation_parameter = Some(c.parameter.name());
                    let _ = d;
                    c.run
                }
                (None, Ok(r)) => r,
                (None, Err(e)) => return Err(e),
            }
        }
    };
    if result.outcome == Outcome::Converged && matches!(problem.model, crate::FlowModel::StressCoefficient(_))
    {
        // Verify the F1 branch with the rheology crate's scan; re-solve with the scan if it differs.
        let check = disc.evaluate(&result.x, &result.ev.f1, true, RootMode::Scan)?;
        if check.max_abs() >= options.tolerance {
            let again = newton(&disc, &mut lu, result.x.clone(), &result.ev.f1, options, RootMode::Scan)?;
            iterations += again.iterations;
            result = again;
        } else {
            result.ev = check;
        }
    }
    let restricted_nodes = (0..disc.n).filter(|&i| result.ev.restricted[i]).collect();
    Ok(SolveResult {
        problem: *problem,
        report: SolveReport {
            outcome: result.outcome,
            iterations,
            residual_max: result.ev.max_abs(),
            residual_scaled: disc.scaled_residual(&result.ev),
            history: result.history,
            continuation_steps,
            continuation_parameter,
            automatic_guess: guess.is_none(),
            restricted_nodes,
            message: result.message,
        },
        state: result.x,
    })
}
