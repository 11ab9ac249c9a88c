//! The inverse problems of shear tests: the void ratio of a stress-controlled test (given σz and
//! γ̇d), and the shear velocity γ̇d that gives a vertical stress σz at a fixed void ratio e.
//!
//! Both are one-dimensional root searches of σz(e, γ̇d) = σz_target on a model's state function. They
//! must survive three features of the models:
//!
//! - **Jumps.** The stress-coefficient model is discontinuous at e = e* (β1 of Eq. 6.15 switches;
//!   READING.md #6), and just below e* Eq. 6.16 has no root for F1 on a thin band of void ratios
//!   (e.g. 0.8492 < e < 0.85 at γ̇d = 10 m/s with Table 6.3). σz therefore jumps from one value to
//!   another with no state between them; a target inside the jump has no state, and the search says
//!   so ([`RheologyError::NoState`] naming the two sides) instead of returning the edge.
//! - **Two branches.** Kinetic theory gives σz = ρ g1 g2/g5 (γ̇d)² in the collisional limit, which
//!   falls with e and rises again in very dilute states (g1 g2/g5 ∝ 1/v_s as v_s → 0, Lun et al.
//!   1984), so a target may be met twice. The returned state is the first crossing from the dense
//!   side, where ∂σz/∂e < 0: the state a stress-controlled test settles to (on the dilute branch a
//!   larger e raises σz, so the sample keeps expanding). Further roots are listed.
//! - **Invalid states.** Where the model has no state (e ≤ e^m, no root of Eq. 6.16) the scan
//!   treats the point as a gap; validity edges are located by bisection so that a root next to a
//!   gap is not lost.
//!
//! Method: the residual ln(σz/σz_target) is tabulated on a grid (logarithmic in e − e^m, or in γ̇d,
//! [`InverseSearch::points_per_decade`] points a decade, plus each known discontinuity and the
//! float just below it); every sign change between neighbouring valid points is bisected to
//! adjacent floating-point numbers, and classified as a root (residual below 10⁻⁹ on both sides) or
//! a jump. The root then carries exact derivatives with respect to the target and the other state
//! variable through `num_dual::implicit_derivative` applied to the same state code.

use num_dual::{Dual, DualNum, implicit_derivative};

use crate::error::{Bounds, Result, RheologyError, check_state};
use crate::state::ModelState;
use crate::{Rheology, Scalar};

/// Search ranges and resolution of the inverse problems.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InverseSearch {
    /// Largest void ratio searched by [`Rheology::void_ratio_at_stress`], dimensionless, > e^m
    /// (default 19, i.e. v_s = 0.05). Models with a smaller upper bound (μ(I): (1 − φ_min)/φ_min)
    /// use theirs.
    pub max_void_ratio: f64,
    /// Smallest shear velocity γ̇d searched by [`Rheology::shear_velocity_at_stress`], m/s, > 0
    /// (default 10⁻⁹ m/s).
    pub min_shear_velocity: f64,
    /// Largest shear velocity γ̇d searched, m/s, > `min_shear_velocity` (default 10⁴ m/s).
    pub max_shear_velocity: f64,
    /// Grid points per decade of the bracketing scan, ≥ 4 (default 40).
    pub points_per_decade: usize,
}

impl Default for InverseSearch {
    fn default() -> Self {
        Self {
            max_void_ratio: 19.0,
            min_shear_velocity: 1e-9,
            max_shear_velocity: 1e4,
            points_per_decade: 40,
        }
    }
}

impl InverseSearch {
    fn validate(&self) -> Result<()> {
        check_state("max_void_ratio", self.max_void_ratio, 0.0, f64::INFINITY, Bounds::Open, "")?;
        check_state("min_shear_velocity", self.min_shear_velocity, 0.0, f64::INFINITY, Bounds::Open, "m/s")?;
        check_state(
            "max_shear_velocity",
            self.max_shear_velocity,
            self.min_shear_velocity,
            f64::INFINITY,
            Bounds::Open,
            "m/s",
        )?;
        check_state("points_per_decade", self.points_per_decade as f64, 4.0, 1e4, Bounds::OpenHigh, "")
    }
}

/// The void ratio of a stress-controlled steady shear state.
#[derive(Clone, Debug, PartialEq)]
pub struct VoidRatioSolution<D> {
    /// Void ratio e of the state on the dense (stress-controlled, ∂σz/∂e < 0) branch; carries the
    /// derivatives of the inputs σz and γ̇d.
    pub void_ratio: D,
    /// The model's state there (σz equals the target to ~10⁻¹⁴ relative).
    pub state: ModelState<D>,
    /// Further void ratios in the search range with the same σz (the dilute branch of kinetic
    /// theory), ascending.
    pub other_void_ratios: Vec<f64>,
}

/// The shear velocity that gives a vertical stress at a fixed void ratio.
#[derive(Clone, Debug, PartialEq)]
pub struct ShearVelocitySolution<D> {
    /// Smallest shear velocity γ̇d (m/s) with σz(e, γ̇d) = σz_target; carries the derivatives of
    /// the inputs e and σz.
    pub shear_velocity: D,
    /// The model's state there.
    pub state: ModelState<D>,
    /// Larger shear velocities in the search range with the same σz, ascending, m/s.
    pub other_shear_velocities: Vec<f64>,
}

/// A discontinuity of σz met by the scan: no state has a σz between the two sides.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Jump {
    /// Last valid abscissa below the jump.
    x_below: f64,
    /// First valid abscissa above the jump.
    x_above: f64,
    /// σz/σz_target − 1 on either side, as ln ratios.
    r_below: f64,
    r_above: f64,
}

/// A root or a jump, in the order met.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Crossing {
    Root(f64),
    Jump(Jump),
}

/// Result of a bracketing scan.
struct Scan {
    crossings: Vec<Crossing>,
    /// Smallest and largest ln(σz/σz_target) among valid points (None if no valid point).
    range: Option<(f64, f64)>,
    /// First error met at an invalid point (for the message when nothing is valid).
    first_error: Option<RheologyError>,
}

/// Residual |ln(σz/σz_target)| below which a bisected bracket is a root, not a jump.
const ROOT_TOLERANCE: f64 = 1e-9;

/// Bisects [lo, hi] (lo < hi) to adjacent floats. `pred` true at `hi`'s side.
fn bisect_to_floats(mut lo: f64, mut hi: f64, mut side_of_hi: impl FnMut(f64) -> bool) -> (f64, f64) {
    for _ in 0..1100 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if side_of_hi(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    (lo, hi)
}

/// Tabulates `f` (the ln residual, or an error where the model has no state) on an ascending
/// grid and finds every crossing of zero.
fn scan(grid: &[f64], f: impl Fn(f64) -> Result<f64>) -> Scan {
    let mut first_error = None;
    let mut eval = |x: f64| match f(x) {
        Ok(r) if r.is_finite() => Some(r),
        Ok(_) => None,
        Err(e) => {
            if first_error.is_none() {
                first_error = Some(e);
            }
            None
        }
    };
    // Tabulate, then insert the validity edges between valid and invalid neighbours.
    let raw: Vec<(f64, Option<f64>)> = grid.iter().map(|&x| (x, eval(x))).collect();
    let mut pts: Vec<(f64, Option<f64>)> = Vec::with_capacity(raw.len() + 8);
    for (i, &(x, r)) in raw.iter().enumerate() {
        if i > 0 {
            let (xp, rp) = raw[i - 1];
            if rp.is_some() != r.is_some() {
                let valid_high = r.is_some();
                let (lo, hi) = bisect_to_floats(xp, x, |m| eval(m).is_some() == valid_high);
                let edge = if valid_high { hi } else { lo };
                if edge > xp && edge < x {
                    pts.push((edge, eval(edge)));
                }
            }
        }
        pts.push((x, r));
    }
    let mut range: Option<(f64, f64)> = None;
    for r in pts.iter().filter_map(|p| p.1) {
        range = Some(range.map_or((r, r), |(a, b)| (a.min(r), b.max(r))));
    }
    let mut crossings = Vec::new();
    let mut last_valid: Option<(f64, f64)> = None;
    let mut gap_since_last = false;
    for &(x, r) in &pts {
        let Some(r) = r else {
            gap_since_last = true;
            continue;
        };
        if r == 0.0 {
            crossings.push(Crossing::Root(x));
        } else if let Some((xl, rl)) = last_valid
            && rl != 0.0
            && (rl < 0.0) != (r < 0.0)
        {
            if gap_since_last {
                crossings.push(Crossing::Jump(Jump { x_below: xl, x_above: x, r_below: rl, r_above: r }));
            } else {
                let high_sign = r > 0.0;
                let mut invalid_inside = false;
                let (lo, hi) = bisect_to_floats(xl, x, |m| match eval(m) {
                    Some(rm) => (rm > 0.0) == high_sign,
                    None => {
                        invalid_inside = true;
                        true
                    }
                });
                let (rlo, rhi) = (eval(lo), eval(hi));
                match (rlo, rhi) {
                    (Some(a), Some(b)) if !invalid_inside && a.abs().max(b.abs()) < ROOT_TOLERANCE => {
                        crossings.push(Crossing::Root(if a.abs() <= b.abs() { lo } else { hi }))
                    }
                    _ => crossings.push(Crossing::Jump(Jump {
                        x_below: lo,
                        x_above: hi,
                        r_below: rlo.unwrap_or(rl),
                        r_above: rhi.unwrap_or(r),
                    })),
                }
            }
        }
        last_valid = Some((x, r));
        gap_since_last = false;
    }
    Scan { crossings, range, first_error }
}

/// Logarithmic grid of `x0 + t`, t from `t_min` to `t_max`, plus the given extra points inside.
fn log_grid(x0: f64, t_min: f64, t_max: f64, per_decade: usize, extra: &[f64]) -> Vec<f64> {
    let decades = (t_max / t_min).log10().max(0.0);
    let n = ((decades * per_decade as f64).ceil() as usize).max(2);
    let mut grid: Vec<f64> =
        (0..=n).map(|k| x0 + t_min * 10f64.powf(decades * k as f64 / n as f64)).collect();
    let (lo, hi) = (x0 + t_min, x0 + t_max);
    grid.extend(extra.iter().copied().filter(|&x| x > lo && x < hi));
    grid.sort_by(f64::total_cmp);
    grid.dedup();
    grid
}

/// The float just below `x`.
fn prev_float(x: f64) -> f64 {
    if x > 0.0 { f64::from_bits(x.to_bits() - 1) } else { x - f64::EPSILON * x.abs().max(f64::MIN_POSITIVE) }
}

/// Describes a crossing list's jump for an error message.
fn describe_jump(j: &Jump, target: f64, var: &str, unit: &str, why: &str) -> String {
    let (below, above) = (target * j.r_below.exp(), target * j.r_above.exp());
    let unit = if unit.is_empty() { String::new() } else { format!(" {unit}") };
    format!(
        "σz jumps from {below:.6e} Pa ({var} = {:.6}{unit}) to {above:.6e} Pa ({var} = {:.6}{unit}) with \
         no state of the model in between{why}",
        j.x_below, j.x_above
    )
}

impl Rheology {
    /// Largest void ratio at which the model has states: (1 − φ_min)/φ_min for μ(I), ∞ otherwise.
    pub fn max_void_ratio(&self) -> f64 {
        match self {
            Rheology::MuI(m) => crate::kinetic::void_ratio(m.min_solid_fraction),
            _ => f64::INFINITY,
        }
    }

    /// Void ratios at which the model's state is discontinuous: e* for the stress-coefficient
    /// model (Eq. 6.15, READING.md #6), none for the others.
    pub fn void_ratio_discontinuities(&self) -> Vec<f64> {
        match self {
            Rheology::StressCoefficient(m) => vec![m.random_loose_void_ratio],
            _ => Vec::new(),
        }
    }

    /// The void ratio of a stress-controlled steady shear test, with the default search
    /// ([`InverseSearch::default`]); see [`Rheology::void_ratio_at_stress_in`].
    pub fn void_ratio_at_stress<D: Scalar>(
        &self,
        sigma_z: D,
        shear_velocity: D,
        density: f64,
    ) -> Result<VoidRatioSolution<D>> {
        self.void_ratio_at_stress_in(sigma_z, shear_velocity, density, &InverseSearch::default())
    }

    /// The void ratio e with σz(e, γ̇d) = `sigma_z` (Pa) at shear velocity γ̇d (m/s) and particle
    /// density ρ (kg/m³): the first crossing from the dense side (see the module docs), with
    /// further crossings in `other_void_ratios`.
    ///
    /// Errors: invalid inputs (σz, γ̇d, ρ ≤ 0 or not finite, invalid parameters) name the quantity;
    /// [`RheologyError::NoState`] when σz is outside the range the model reaches at this γ̇d
    /// (the message gives that range) or falls in a jump of σz(e).
    pub fn void_ratio_at_stress_in<D: Scalar>(
        &self,
        sigma_z: D,
        shear_velocity: D,
        density: f64,
        search: &InverseSearch,
    ) -> Result<VoidRatioSolution<D>> {
        self.validate()?;
        search.validate()?;
        let (target, gd) = (sigma_z.re(), shear_velocity.re());
        check_state("sigma_z", target, 0.0, f64::INFINITY, Bounds::Open, "Pa")?;
        check_state("shear_velocity", gd, 0.0, f64::INFINITY, Bounds::Open, "m/s")?;
        check_state("density", density, 0.0, f64::INFINITY, Bounds::Open, "kg/m³")?;
        let e_min = self.min_void_ratio();
        let e_max = search.max_void_ratio.min(self.max_void_ratio());
        check_state("max_void_ratio", e_max, e_min, f64::INFINITY, Bounds::Open, "")?;
        let extra: Vec<f64> =
            self.void_ratio_discontinuities().into_iter().flat_map(|d| [prev_float(d), d]).collect();
        let t_min = 1e-10 * e_min.abs().max(1.0);
        let grid = log_grid(e_min, t_min, e_max - e_min, search.points_per_decade, &extra);
        let residual = |e: f64| self.state(e, gd, density).map(|s| (s.sigma_z / target).ln());
        let sc = scan(&grid, residual);
        let what = format!("σz = {target} Pa at γ̇d = {gd} m/s ({})", self.kind());
        let roots: Vec<f64> = sc
            .crossings
            .iter()
            .filter_map(|c| match c {
                Crossing::Root(x) => Some(*x),
                Crossing::Jump(_) => None,
            })
            .collect();
        match sc.crossings.first() {
            Some(Crossing::Root(e)) => {
                let e_root = *e;
                let args = [shear_velocity, sigma_z];
                let e_d: D = implicit_derivative::<_, D, [Dual<D>; 2]>(
                    |e, p: &[Dual<D>; 2]| {
                        self.state(e, p[0], density)
                            .map(|s| (s.sigma_z / p[1]).ln())
                            .unwrap_or(Dual::from(f64::NAN))
                    },
                    e_root,
                    &args,
                );
                let state = self.state(e_d, shear_velocity, density)?;
                Ok(VoidRatioSolution {
                    void_ratio: e_d,
                    state,
                    other_void_ratios: roots.into_iter().skip(1).collect(),
                })
            }
            Some(Crossing::Jump(j)) => {
                let mut reason = describe_jump(
                    j,
                    target,
                    "e",
                    "",
                    " (the stress-coefficient model's switch at e* and the band below e* where Eq. 6.16 \
                     has no root for F1: READING.md #6, #7)",
                );
                if !roots.is_empty() {
                    reason.push_str(&format!(
                        "; the target is met again only on the dilute branch at e = {roots:?}, where \
                         ∂σz/∂e > 0 (not a stress-controlled state)"
                    ));
                }
                Err(RheologyError::NoState { target: what, reason })
            }
            None => Err(RheologyError::NoState {
                target: what,
                reason: range_reason(&sc, target, &format!("e in ({e_min}, {e_max}]")),
            }),
        }
    }

    /// The shear velocity at a fixed void ratio that gives a vertical stress, with the default
    /// search ([`InverseSearch::default`]); see [`Rheology::shear_velocity_at_stress_in`].
    pub fn shear_velocity_at_stress<D: Scalar>(
        &self,
        void_ratio: D,
        sigma_z: D,
        density: f64,
    ) -> Result<ShearVelocitySolution<D>> {
        self.shear_velocity_at_stress_in(void_ratio, sigma_z, density, &InverseSearch::default())
    }

    /// The smallest shear velocity γ̇d (m/s) with σz(e, γ̇d) = `sigma_z` (Pa) at void ratio e and
    /// particle density ρ (kg/m³), searched on [min_shear_velocity, max_shear_velocity].
    ///
    /// Errors: invalid inputs name the quantity; [`RheologyError::NoState`] when σz is below the
    /// model's rate-independent stress at this e (the quasi-static limit γ̇d → 0⁺ of the frictional
    /// models: σz ≥ σz^f(e)), above what the search range reaches, or in a jump.
    pub fn shear_velocity_at_stress_in<D: Scalar>(
        &self,
        void_ratio: D,
        sigma_z: D,
        density: f64,
        search: &InverseSearch,
    ) -> Result<ShearVelocitySolution<D>> {
        self.validate()?;
        search.validate()?;
        let (e, target) = (void_ratio.re(), sigma_z.re());
        check_state("sigma_z", target, 0.0, f64::INFINITY, Bounds::Open, "Pa")?;
        check_state("density", density, 0.0, f64::INFINITY, Bounds::Open, "kg/m³")?;
        // The state at the lower end checks e (and gives the clearest error for it).
        self.state(e, search.min_shear_velocity, density).map(|_| ()).or_else(|err| match err {
            RheologyError::InvalidState { .. } | RheologyError::InvalidParameter { .. } => Err(err),
            _ => Ok(()),
        })?;
        let (lo, hi) = (search.min_shear_velocity, search.max_shear_velocity);
        let grid = log_grid(0.0, lo, hi, search.points_per_decade, &[]);
        let residual = |gd: f64| self.state(e, gd, density).map(|s| (s.sigma_z / target).ln());
        let sc = scan(&grid, residual);
        let what = format!("σz = {target} Pa at e = {e} ({})", self.kind());
        let roots: Vec<f64> = sc
            .crossings
            .iter()
            .filter_map(|c| match c {
                Crossing::Root(x) => Some(*x),
                Crossing::Jump(_) => None,
            })
            .collect();
        match sc.crossings.first() {
            Some(Crossing::Root(gd)) => {
                let gd_root = *gd;
                let args = [void_ratio, sigma_z];
                let gd_d: D = implicit_derivative::<_, D, [Dual<D>; 2]>(
                    |gd, p: &[Dual<D>; 2]| {
                        self.state(p[0], gd, density)
                            .map(|s| (s.sigma_z / p[1]).ln())
                            .unwrap_or(Dual::from(f64::NAN))
                    },
                    gd_root,
                    &args,
                );
                let state = self.state(void_ratio, gd_d, density)?;
                Ok(ShearVelocitySolution {
                    shear_velocity: gd_d,
                    state,
                    other_shear_velocities: roots.into_iter().skip(1).collect(),
                })
            }
            Some(Crossing::Jump(j)) => Err(RheologyError::NoState {
                target: what,
                reason: describe_jump(
                    j,
                    target,
                    "γ̇d",
                    "m/s",
                    &sc.first_error.as_ref().map(|e| format!(" ({e})")).unwrap_or_default(),
                ),
            }),
            None => {
                let mut reason = range_reason(&sc, target, &format!("γ̇d in [{lo}, {hi}] m/s"));
                if let Some((rmin, _)) = sc.range
                    && rmin > 0.0
                {
                    reason.push_str(
                        " (σz cannot fall below the rate-independent frictional stress of this void \
                         ratio, reached as γ̇d → 0)",
                    );
                }
                Err(RheologyError::NoState { target: what, reason })
            }
        }
    }
}

/// The message for a target outside the range a scan reached.
fn range_reason(sc: &Scan, target: f64, domain: &str) -> String {
    match sc.range {
        Some((a, b)) => format!(
            "σz ranges over [{:.6e}, {:.6e}] Pa for {domain}, and {target} Pa is outside it",
            target * a.exp(),
            target * b.exp()
        ),
        None => format!(
            "the model has no valid state for {domain}{}",
            sc.first_error.as_ref().map(|e| format!(" (e.g. {e})")).unwrap_or_default()
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scan_finds_roots_and_jumps_and_gaps() {
        // f = x − 1 for x < 2 (root at 1), gap on [2, 3), f = −(x − 3.5) ... jumps sign across the gap.
        let f = |x: f64| -> Result<f64> {
            if x < 2.0 {
                Ok(x - 1.0)
            } else if x < 3.0 {
                Err(RheologyError::NoState { target: "x".into(), reason: "gap".into() })
            } else {
                Ok(x - 5.0)
            }
        };
        let grid: Vec<f64> = (0..=60).map(|k| 0.1 * k as f64).collect();
        let sc = scan(&grid, f);
        assert_eq!(sc.crossings.len(), 3, "{:?}", sc.crossings);
        assert!(matches!(sc.crossings[0], Crossing::Root(x) if (x - 1.0).abs() < 1e-12));
        match sc.crossings[1] {
            Crossing::Jump(j) => {
                assert!((j.x_below - 2.0).abs() < 1e-12 && (j.x_above - 3.0).abs() < 1e-12, "{j:?}")
            }
            other => panic!("{other:?}"),
        }
        assert!(matches!(sc.crossings[2], Crossing::Root(x) if (x - 5.0).abs() < 1e-12));
        // A step without a gap is a jump, located to adjacent floats.
        let step = |x: f64| -> Result<f64> { Ok(if x < 0.55 { 1.0 } else { -1.0 }) };
        let sc = scan(&grid, step);
        match sc.crossings.as_slice() {
            [Crossing::Jump(j)] => {
                assert!(j.x_below < 0.55 && j.x_above >= 0.55 && j.x_above - j.x_below < 1e-15)
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn log_grid_includes_extra_points_and_ends() {
        let g = log_grid(0.5, 1e-3, 10.0, 10, &[0.85, 100.0]);
        assert!((g[0] - 0.501).abs() < 1e-15 && (g.last().unwrap() - 10.5).abs() < 1e-12);
        assert!(g.contains(&0.85) && !g.contains(&100.0));
        assert!(g.windows(2).all(|w| w[0] < w[1]));
        assert!(prev_float(0.85) < 0.85 && prev_float(0.85) > 0.85 - 1e-15);
    }
}
