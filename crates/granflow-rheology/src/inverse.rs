//! The inverse problems of shear tests: the void ratio of a stress-controlled test (given σz and
//! γ̇d), and the shear velocity γ̇d that gives a vertical stress σz at a fixed void ratio e.
//!
//! Both are one-dimensional root searches of σz(e, γ̇d) = σz_target on a model's state function. They
//! must survive three features of the models:
//!
//! - **Jumps.** The stress-coefficient model is discontinuous at e = e* (β1 of Eq. 6.15 switches;
//!   docs/thesis-conventions.md, "The β1 switch at e = e*"), and just below e* Eq. 6.16 has no
//!   root for F1 on a thin band of void ratios (e.g. 0.8492 < e < 0.85 at γ̇d = 10 m/s with
//!   Table 6.3). σz therefore jumps from one value to another with no state between them; a target
//!   inside the jump has no state, and the search says so ([`RheologyError::NoState`] naming the
//!   two sides) instead of returning the edge.
//! - **Several branches.** Kinetic theory gives σz = ρ g1 g2/g5 (γ̇d)² in the collisional limit,
//!   which falls with e and rises again in very dilute states (g1 g2/g5 ∝ 1/v_s as v_s → 0, Lun et
//!   al. 1984), so a target may be met twice in e. The stress-coefficient model's σz(γ̇d) at fixed
//!   e falls slightly as γ̇d rises just above the quasi-static boundary I*_cs (F1 turns up there), so
//!   a target may be met twice in γ̇d. The returned state is the first *stable* crossing:
//!   ∂σz/∂e < 0 for the void ratio (a stress-controlled sample that dilates loses stress and comes
//!   back; on the dilute branch it would keep expanding) and ∂σz/∂γ̇d > 0 for the shear velocity
//!   (a stress that falls as the rate rises is a negative viscosity, unstable in shear). Every other
//!   root is listed; when only unstable roots exist the answer is an error that lists them.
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
    /// Largest step of the void-ratio scan, > 0 (default 0.02): the logarithmic grid in e − e^m
    /// is refined where its steps would be longer, so two roots closer than this are not missed.
    pub max_void_ratio_step: f64,
}

impl Default for InverseSearch {
    fn default() -> Self {
        Self {
            max_void_ratio: 19.0,
            min_shear_velocity: 1e-9,
            max_shear_velocity: 1e4,
            points_per_decade: 40,
            max_void_ratio_step: 0.02,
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
        check_state("points_per_decade", self.points_per_decade as f64, 4.0, 1e4, Bounds::OpenHigh, "")?;
        check_state("max_void_ratio_step", self.max_void_ratio_step, 0.0, f64::INFINITY, Bounds::Open, "")
    }
}

/// The void ratio of a stress-controlled steady shear state.
#[derive(Clone, Debug, PartialEq)]
pub struct VoidRatioSolution<D> {
    /// Void ratio e of the first stable state (∂σz/∂e ≤ 0) from the dense side; carries the
    /// derivatives of the inputs σz and γ̇d.
    pub void_ratio: D,
    /// The model's state there (σz equals the target to ~10⁻¹⁴ relative).
    pub state: ModelState<D>,
    /// Every other void ratio in the search range with the same σz (e.g. the dilute branch of
    /// kinetic theory), ascending.
    pub other_void_ratios: Vec<f64>,
}

/// The shear velocity that gives a vertical stress at a fixed void ratio.
#[derive(Clone, Debug, PartialEq)]
pub struct ShearVelocitySolution<D> {
    /// Smallest stable (∂σz/∂γ̇d ≥ 0) shear velocity γ̇d (m/s) with σz(e, γ̇d) = σz_target;
    /// carries the derivatives of the inputs e and σz.
    pub shear_velocity: D,
    /// The model's state there.
    pub state: ModelState<D>,
    /// Every other shear velocity in the search range with the same σz, ascending, m/s.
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

/// How the residual crosses zero as the scanned variable grows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Slope {
    Rising,
    Falling,
    /// Touches zero at a fold (tangent root).
    Flat,
}

impl Jump {
    fn slope(&self) -> Slope {
        if self.r_above > self.r_below { Slope::Rising } else { Slope::Falling }
    }
}

/// A root or a jump, in the order met.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Crossing {
    Root(f64, Slope),
    Jump(Jump),
}

/// The crossing a scan settles on for a wanted (stable) slope.
enum Choice {
    /// The first stable root, and every other root.
    Root(f64, Vec<f64>),
    /// A jump in the stable direction met before any stable root, and every root.
    Jump(Jump, Vec<f64>),
    /// Only roots of the unstable slope.
    Unstable(Vec<f64>),
    /// No crossing at all.
    Nothing,
}

fn choose(crossings: &[Crossing], stable: Slope) -> Choice {
    let roots = |skip: Option<f64>| -> Vec<f64> {
        crossings
            .iter()
            .filter_map(|c| match c {
                Crossing::Root(x, _) if Some(*x) != skip => Some(*x),
                _ => None,
            })
            .collect()
    };
    let first = crossings.iter().find(|c| match c {
        Crossing::Root(_, slope) => *slope == stable || *slope == Slope::Flat,
        Crossing::Jump(j) => j.slope() == stable,
    });
    match first {
        Some(Crossing::Root(x, _)) => Choice::Root(*x, roots(Some(*x))),
        Some(Crossing::Jump(j)) => Choice::Jump(*j, roots(None)),
        None if crossings.iter().any(|c| matches!(c, Crossing::Root(..))) => Choice::Unstable(roots(None)),
        None => Choice::Nothing,
    }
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
            // On a grid point: the slope from the previous valid point (rising if it was below).
            let slope = match last_valid {
                Some((_, rl)) if rl < 0.0 => Slope::Rising,
                Some((_, rl)) if rl > 0.0 => Slope::Falling,
                _ => Slope::Flat,
            };
            crossings.push(Crossing::Root(x, slope));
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
                        let slope = if high_sign { Slope::Rising } else { Slope::Falling };
                        crossings.push(Crossing::Root(if a.abs() <= b.abs() { lo } else { hi }, slope))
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
    if crossings.is_empty() {
        // A target near a fold of σz (its minimum between the dense and dilute branches of kinetic
        // theory, say) may cross zero twice inside one grid cell, or only touch it.
        crossings
            .extend(hidden_roots(&pts, &mut eval).into_iter().map(|(x, slope)| Crossing::Root(x, slope)));
    }
    Scan { crossings, range, first_error }
}

/// Crossings hidden inside one grid cell around the point of smallest |residual| when the scan
/// found none: the residual keeps one sign on the grid, so its extremum towards zero is located
/// by golden-section search between the point's valid neighbours. If it changes sign there, both
/// crossings are bisected; if it only touches zero (to [`ROOT_TOLERANCE`]), that is a root at a fold.
fn hidden_roots(pts: &[(f64, Option<f64>)], eval: &mut impl FnMut(f64) -> Option<f64>) -> Vec<(f64, Slope)> {
    let Some((i, r0)) = pts
        .iter()
        .enumerate()
        .filter_map(|(i, p)| p.1.map(|r| (i, r)))
        .min_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
    else {
        return Vec::new();
    };
    let sign = if r0 < 0.0 { -1.0 } else { 1.0 };
    let valid = |j: usize| pts.get(j).and_then(|p| p.1.map(|_| p.0));
    let (a0, b0) = (i.checked_sub(1).and_then(valid).unwrap_or(pts[i].0), valid(i + 1).unwrap_or(pts[i].0));
    // q = sign·residual is positive on the grid; minimise it.
    let mut q = |x: f64| eval(x).map_or(f64::INFINITY, |r| sign * r);
    let (mut a, mut b) = (a0, b0);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    let (mut qc, mut qd) = (q(c), q(d));
    for _ in 0..200 {
        if qc.min(qd) < 0.0 || b - a <= 4.0 * f64::EPSILON * a.abs().max(b.abs()) {
            break;
        }
        if qc < qd {
            (b, d, qd) = (d, c, qc);
            c = b - g * (b - a);
            qc = q(c);
        } else {
            (a, c, qc) = (c, d, qd);
            d = a + g * (b - a);
            qd = q(d);
        }
    }
    let (x_min, q_min) = if qc < qd { (c, qc) } else { (d, qd) };
    if q_min < 0.0 {
        // The residual leaves its grid sign and comes back: first crossing away from `sign`.
        let (down, up) =
            if sign > 0.0 { (Slope::Falling, Slope::Rising) } else { (Slope::Rising, Slope::Falling) };
        let mut roots = Vec::new();
        for (lo, hi, high_negative, slope) in [(a0, x_min, true, down), (x_min, b0, false, up)] {
            let (l, h) = bisect_to_floats(lo, hi, |m| (q(m) < 0.0) == high_negative);
            roots.push((if q(l).abs() <= q(h).abs() { l } else { h }, slope));
        }
        roots
    } else if q_min < ROOT_TOLERANCE {
        vec![(x_min, Slope::Flat)]
    } else {
        Vec::new()
    }
}

/// Logarithmic grid of `x0 + t`, t from `t_min` up to the end point `hi` (exactly, so that a
/// target reached only at the end of the range is found), plus the given extra points inside.
fn log_grid(x0: f64, t_min: f64, hi: f64, per_decade: usize, extra: &[f64]) -> Vec<f64> {
    let t_max = hi - x0;
    let decades = (t_max / t_min).log10().max(0.0);
    let n = ((decades * per_decade as f64).ceil() as usize).max(2);
    let mut grid: Vec<f64> =
        (0..n).map(|k| x0 + t_min * 10f64.powf(decades * k as f64 / n as f64)).filter(|&x| x < hi).collect();
    grid.push(hi);
    let lo = x0 + t_min;
    grid.extend(extra.iter().copied().filter(|&x| x > lo && x < hi));
    grid.sort_by(f64::total_cmp);
    grid.dedup();
    grid
}

/// Splits every step of an ascending grid longer than `max_step` into equal parts.
fn refine(grid: &mut Vec<f64>, max_step: f64) {
    let mut out = Vec::with_capacity(grid.len());
    for w in grid.windows(2) {
        out.push(w[0]);
        let parts = ((w[1] - w[0]) / max_step).ceil().min(1e6) as usize;
        out.extend((1..parts).map(|k| w[0] + (w[1] - w[0]) * k as f64 / parts as f64));
    }
    out.extend(grid.last().copied());
    *grid = out;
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
    /// model (Eq. 6.15; docs/thesis-conventions.md, "The β1 switch at e = e*"), none for the others.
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
    /// density ρ (kg/m³): the first stable crossing (∂σz/∂e ≤ 0) from the dense side (see the
    /// module docs), with every other crossing in `other_void_ratios`.
    ///
    /// Errors: invalid inputs (σz, γ̇d, ρ ≤ 0 or not finite, invalid parameters) name the quantity;
    /// [`RheologyError::NoState`] when σz is outside the range the model reaches at this γ̇d
    /// (the message gives that range), falls in a jump of σz(e), or is met only where ∂σz/∂e > 0.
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
        let mut grid = log_grid(e_min, t_min, e_max, search.points_per_decade, &extra);
        refine(&mut grid, search.max_void_ratio_step);
        let residual = |e: f64| self.state(e, gd, density).map(|s| (s.sigma_z / target).ln());
        let sc = scan(&grid, residual);
        let what = format!("σz = {target} Pa at γ̇d = {gd} m/s ({})", self.kind());
        match choose(&sc.crossings, Slope::Falling) {
            Choice::Root(e_root, others) => {
                let e_d: D = implicit_derivative::<_, D, [Dual<D>; 2]>(
                    |e, p: &[Dual<D>; 2]| self.log_stress_residual(e, p[0], p[1], density),
                    e_root,
                    &[shear_velocity, sigma_z],
                );
                let state = self.state(e_d, shear_velocity, density)?;
                Ok(VoidRatioSolution { void_ratio: e_d, state, other_void_ratios: others })
            }
            Choice::Jump(j, others) => {
                let mut reason = describe_jump(
                    &j,
                    target,
                    "e",
                    "",
                    " (the stress-coefficient model's switch at e* and the band below e* where Eq. 6.16 \
                     has no root for F1: thesis Eq. 6.15, 6.16)",
                );
                if !others.is_empty() {
                    reason.push_str(&format!(
                        "; the target is met elsewhere only where ∂σz/∂e > 0 (not a stress-controlled \
                         state), at e = {others:?}"
                    ));
                }
                Err(RheologyError::NoState { target: what, reason })
            }
            Choice::Unstable(roots) => Err(RheologyError::NoState {
                target: what,
                reason: format!(
                    "σz reaches the target only where ∂σz/∂e > 0 (the dilute branch, mechanically unstable \
                     under stress control), at e = {roots:?}"
                ),
            }),
            Choice::Nothing => Err(RheologyError::NoState {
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

    /// The smallest stable (∂σz/∂γ̇d ≥ 0) shear velocity γ̇d (m/s) with σz(e, γ̇d) = `sigma_z` (Pa)
    /// at void ratio e and particle density ρ (kg/m³), searched on [min_shear_velocity,
    /// max_shear_velocity]; every other crossing is in `other_shear_velocities`.
    ///
    /// Errors: invalid inputs name the quantity; [`RheologyError::NoState`] when σz is below the
    /// model's rate-independent stress at this e (the quasi-static limit γ̇d → 0⁺ of the frictional
    /// models: σz ≥ σz^f(e)), above what the search range reaches, in a jump, or met only where
    /// ∂σz/∂γ̇d < 0.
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
        match choose(&sc.crossings, Slope::Rising) {
            Choice::Root(gd_root, others) => {
                let gd_d: D = implicit_derivative::<_, D, [Dual<D>; 2]>(
                    |gd, p: &[Dual<D>; 2]| self.log_stress_residual(p[0], gd, p[1], density),
                    gd_root,
                    &[void_ratio, sigma_z],
                );
                let state = self.state(void_ratio, gd_d, density)?;
                Ok(ShearVelocitySolution { shear_velocity: gd_d, state, other_shear_velocities: others })
            }
            Choice::Jump(j, _) => Err(RheologyError::NoState {
                target: what,
                reason: describe_jump(
                    &j,
                    target,
                    "γ̇d",
                    "m/s",
                    &sc.first_error.as_ref().map(|e| format!(" ({e})")).unwrap_or_default(),
                ),
            }),
            Choice::Unstable(roots) => Err(RheologyError::NoState {
                target: what,
                reason: format!(
                    "σz reaches the target only where ∂σz/∂γ̇d < 0 (a stress falling with the rate, \
                     unstable in shear), at γ̇d = {roots:?} m/s"
                ),
            }),
            Choice::Nothing => {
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

    /// ln(σz(e, γ̇d)/σz_target) in a nested dual type, for the implicit derivatives of the roots
    /// (NaN where the model has no state, which cannot happen at a root found by the scan).
    fn log_stress_residual<D: Scalar>(
        &self,
        e: Dual<D>,
        gd: Dual<D>,
        target: Dual<D>,
        density: f64,
    ) -> Dual<D> {
        self.state(e, gd, density).map(|s| (s.sigma_z / target).ln()).unwrap_or(Dual::from(f64::NAN))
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
        assert!(matches!(sc.crossings[0], Crossing::Root(x, Slope::Rising) if (x - 1.0).abs() < 1e-12));
        match sc.crossings[1] {
            Crossing::Jump(j) => {
                assert!((j.x_below - 2.0).abs() < 1e-12 && (j.x_above - 3.0).abs() < 1e-12, "{j:?}")
            }
            other => panic!("{other:?}"),
        }
        assert!(matches!(sc.crossings[2], Crossing::Root(x, Slope::Rising) if (x - 5.0).abs() < 1e-12));
        // The gap's jump falls (from +1 to −2): it is the first falling crossing.
        assert!(matches!(choose(&sc.crossings, Slope::Falling), Choice::Jump(_, roots) if roots.len() == 2));
        assert!(
            matches!(choose(&sc.crossings, Slope::Rising), Choice::Root(x, others) if (x - 1.0).abs() < 1e-12 && others.len() == 1)
        );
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
    fn roots_hidden_in_one_cell_are_found() {
        let grid: Vec<f64> = (0..=30).map(|k| 0.13 * k as f64).collect();
        // Touches zero at x = 2 between grid points: a root at the fold.
        let sc = scan(&grid, |x| Ok((x - 2.0) * (x - 2.0)));
        match sc.crossings.as_slice() {
            [Crossing::Root(x, Slope::Flat)] => assert!((x - 2.0).abs() < 1e-4, "{x}"),
            other => panic!("{other:?}"),
        }
        // Dips below zero between 1.98 and 2.02, inside the cell (1.95, 2.08): both roots.
        let sc = scan(&grid, |x| Ok((x - 1.98) * (x - 2.02)));
        match sc.crossings.as_slice() {
            [Crossing::Root(a, Slope::Falling), Crossing::Root(b, Slope::Rising)] => {
                assert!((a - 1.98).abs() < 1e-12 && (b - 2.02).abs() < 1e-12, "{a} {b}")
            }
            other => panic!("{other:?}"),
        }
        // A minimum above zero is no root.
        assert!(scan(&grid, |x| Ok((x - 2.0) * (x - 2.0) + 1e-6)).crossings.is_empty());
        let mut g = vec![0.0, 1.0, 1.05];
        refine(&mut g, 0.3);
        assert_eq!(g, vec![0.0, 0.25, 0.5, 0.75, 1.0, 1.05]);
    }

    #[test]
    fn log_grid_includes_extra_points_and_ends() {
        let g = log_grid(0.5, 1e-3, 10.5, 10, &[0.85, 100.0]);
        assert!((g[0] - 0.501).abs() < 1e-15 && *g.last().unwrap() == 10.5);
        assert!(g.contains(&0.85) && !g.contains(&100.0));
        assert!(g.windows(2).all(|w| w[0] < w[1]));
        assert!(prev_float(0.85) < 0.85 && prev_float(0.85) > 0.85 - 1e-15);
    }
}
