//! Levenberg–Marquardt for small dense problems (a handful of parameters, tens to hundreds of
//! residuals), written out here rather than taken from a crate.
//!
//! Why not a crate: the problems have ≤ 13 unknowns, so the linear algebra is a p × p Cholesky
//! solve; the residual function fails (no state of the model, Eq. 6.16 without a root, e ≤ e^m)
//! in parts of parameter space, and the step logic must treat a failed evaluation as a rejected
//! step (raise the damping and retry) rather than as an error, which the `levenberg-marquardt`
//! crate's `LeastSquaresProblem` trait does not express; and the Jacobian is a finite-difference
//! one (see [`super`]) whose evaluations may fail too. About 150 lines are easier to audit than
//! an adapter.
//!
//! Algorithm: K. Levenberg (1944), Q. Appl. Math. 2:164; D. W. Marquardt (1963), J. SIAM 11:431
//! (damping scaled by diag(JᵀJ)); damping update and gain ratio of H. B. Nielsen (1999), *Damping
//! parameter in Marquardt's method*, IMM-REP-1999-05 (DTU), as in K. Madsen, H. B. Nielsen,
//! O. Tingleff (2004), *Methods for non-linear least squares problems*, Alg. 3.16.

/// Row-major dense matrix of `rows` × `cols`.
#[derive(Clone, Debug, PartialEq)]
pub struct Matrix {
    /// Number of rows.
    pub rows: usize,
    /// Number of columns.
    pub cols: usize,
    /// Entries, row by row.
    pub data: Vec<f64>,
}

impl Matrix {
    /// A zero matrix.
    pub fn zeros(rows: usize, cols: usize) -> Self {
        Self { rows, cols, data: vec![0.0; rows * cols] }
    }

    /// Entry (i, j).
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.data[i * self.cols + j]
    }

    /// Sets entry (i, j).
    pub fn set(&mut self, i: usize, j: usize, v: f64) {
        self.data[i * self.cols + j] = v;
    }

    /// JᵀJ (cols × cols).
    pub fn gram(&self) -> Matrix {
        let p = self.cols;
        let mut a = Matrix::zeros(p, p);
        for i in 0..self.rows {
            let row = &self.data[i * p..(i + 1) * p];
            for j in 0..p {
                for k in 0..=j {
                    a.data[j * p + k] += row[j] * row[k];
                }
            }
        }
        for j in 0..p {
            for k in 0..j {
                a.data[k * p + j] = a.data[j * p + k];
            }
        }
        a
    }

    /// Jᵀr.
    pub fn transpose_times(&self, r: &[f64]) -> Vec<f64> {
        let p = self.cols;
        let mut g = vec![0.0; p];
        for (i, ri) in r.iter().enumerate().take(self.rows) {
            for (j, gj) in g.iter_mut().enumerate() {
                *gj += self.data[i * p + j] * ri;
            }
        }
        g
    }
}

/// Cholesky factor L (lower, row-major) of a symmetric positive-definite matrix; `None` if a
/// pivot is not positive (the matrix is singular or indefinite to working precision).
pub fn cholesky(a: &Matrix) -> Option<Matrix> {
    let n = a.rows;
    let mut l = Matrix::zeros(n, n);
    for j in 0..n {
        let mut d = a.get(j, j);
        for k in 0..j {
            d -= l.get(j, k).powi(2);
        }
        if !(d > 0.0 && d.is_finite()) {
            return None;
        }
        let d = d.sqrt();
        l.set(j, j, d);
        for i in j + 1..n {
            let mut s = a.get(i, j);
            for k in 0..j {
                s -= l.get(i, k) * l.get(j, k);
            }
            l.set(i, j, s / d);
        }
    }
    Some(l)
}

/// Solves L Lᵀ x = b.
pub fn cholesky_solve(l: &Matrix, b: &[f64]) -> Vec<f64> {
    let n = l.rows;
    let mut y = b.to_vec();
    for i in 0..n {
        for k in 0..i {
            y[i] -= l.get(i, k) * y[k];
        }
        y[i] /= l.get(i, i);
    }
    for i in (0..n).rev() {
        for k in i + 1..n {
            y[i] -= l.get(k, i) * y[k];
        }
        y[i] /= l.get(i, i);
    }
    y
}

/// Inverse of a symmetric positive-definite matrix, scaled to unit diagonal first (so that
/// parameters of very different magnitudes, e.g. m2 ≈ 250 and I*_cs ≈ 10⁻⁵, do not spoil the
/// pivots); `None` if it is singular to working precision.
pub fn spd_inverse(a: &Matrix) -> Option<Matrix> {
    let n = a.rows;
    let scale: Vec<f64> = (0..n).map(|i| a.get(i, i).sqrt()).collect();
    if scale.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
        return None;
    }
    let mut b = a.clone();
    for i in 0..n {
        for j in 0..n {
            b.set(i, j, a.get(i, j) / (scale[i] * scale[j]));
        }
    }
    let l = cholesky(&b)?;
    // A condition number beyond ~1e14 leaves no significant digit in the inverse.
    let (dmin, dmax) =
        (0..n).map(|i| l.get(i, i)).fold((f64::INFINITY, 0.0f64), |(lo, hi), d| (lo.min(d), hi.max(d)));
    if (dmax / dmin).powi(2) > 1e14 {
        return None;
    }
    let mut inv = Matrix::zeros(n, n);
    for j in 0..n {
        let mut e = vec![0.0; n];
        e[j] = 1.0;
        let x = cholesky_solve(&l, &e);
        for i in 0..n {
            inv.set(i, j, x[i] / (scale[i] * scale[j]));
        }
    }
    Some(inv)
}

/// A least-squares problem in unconstrained coordinates u: residuals r(u) and their Jacobian.
/// Either may fail (`None`): the step is then rejected.
pub trait Problem {
    /// Residual vector at u, or `None` where the model has no state.
    fn residuals(&self, u: &[f64]) -> Option<Vec<f64>>;
    /// Jacobian ∂r/∂u at u (given r(u)), or `None` where it cannot be evaluated.
    fn jacobian(&self, u: &[f64], r: &[f64]) -> Option<Matrix>;
}

/// Stopping rules and limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// Most iterations (Jacobian evaluations).
    pub max_iterations: usize,
    /// Stop when ‖Jᵀr‖∞ falls below this.
    pub gradient_tolerance: f64,
    /// Stop when the step is below this times (‖u‖ + this).
    pub step_tolerance: f64,
    /// Stop when an accepted step lowers the cost ½‖r‖² by less than this fraction.
    pub cost_tolerance: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Self { max_iterations: 200, gradient_tolerance: 1e-10, step_tolerance: 1e-10, cost_tolerance: 1e-12 }
    }
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// The last accepted point.
    pub u: Vec<f64>,
    /// ½‖r‖² there.
    pub cost: f64,
    /// Iterations (Jacobian evaluations) done.
    pub iterations: usize,
    /// Whether a convergence test was met (else the limit of iterations or of damping).
    pub converged: bool,
    /// Which rule stopped it.
    pub reason: String,
}

/// Levenberg–Marquardt from `u0` (Madsen, Nielsen & Tingleff 2004, Alg. 3.16, with Marquardt's
/// diag(JᵀJ) scaling). `None` when the residuals cannot be evaluated at `u0`.
pub fn minimize(problem: &impl Problem, u0: &[f64], settings: &Settings) -> Option<Outcome> {
    let cost = |r: &[f64]| 0.5 * r.iter().map(|x| x * x).sum::<f64>();
    let mut u = u0.to_vec();
    let mut r = problem.residuals(&u)?;
    let mut f = cost(&r);
    let p = u.len();
    let mut mu: Option<f64> = None;
    let mut nu = 2.0;
    let done = |u: Vec<f64>, f: f64, it: usize, converged: bool, reason: &str| {
        Some(Outcome { u, cost: f, iterations: it, converged, reason: reason.into() })
    };
    for it in 1..=settings.max_iterations {
        let Some(j) = problem.jacobian(&u, &r) else {
            return done(u, f, it, false, "the Jacobian could not be evaluated");
        };
        let a = j.gram();
        let g = j.transpose_times(&r);
        if g.iter().fold(0.0f64, |m, x| m.max(x.abs())) <= settings.gradient_tolerance {
            return done(u, f, it, true, "gradient below tolerance");
        }
        let diag: Vec<f64> = (0..p).map(|i| a.get(i, i).max(1e-12 * (1.0 + f))).collect();
        let mu_now = *mu.get_or_insert(1e-3);
        let mut damping = mu_now;
        // Inner loop: raise the damping until a step lowers the cost.
        loop {
            let mut m = a.clone();
            for (i, d) in diag.iter().enumerate() {
                m.set(i, i, a.get(i, i) + damping * d);
            }
            let step = cholesky(&m).map(|l| {
                let neg: Vec<f64> = g.iter().map(|x| -x).collect();
                cholesky_solve(&l, &neg)
            });
            let Some(h) = step else {
                damping *= nu;
                nu *= 2.0;
                if damping > 1e16 {
                    return done(u, f, it, false, "damping grew without bound");
                }
                continue;
            };
            let h_norm = h.iter().map(|x| x * x).sum::<f64>().sqrt();
            let u_norm = u.iter().map(|x| x * x).sum::<f64>().sqrt();
            if h_norm <= settings.step_tolerance * (u_norm + settings.step_tolerance) {
                return done(u, f, it, true, "step below tolerance");
            }
            let u_new: Vec<f64> = u.iter().zip(&h).map(|(a, b)| a + b).collect();
            // Predicted decrease L(0) − L(h) = ½ hᵀ(μ D h − g).
            let predicted: f64 = 0.5
                * h.iter()
                    .zip(&g)
                    .zip(&diag)
                    .map(|((hi, gi), di)| hi * (damping * di * hi - gi))
                    .sum::<f64>();
            let trial = problem.residuals(&u_new).map(|rn| (cost(&rn), rn));
            match trial {
                Some((f_new, r_new)) if f_new.is_finite() && f_new < f && predicted > 0.0 => {
                    let rho = (f - f_new) / predicted;
                    let relative = (f - f_new) / f.max(f64::MIN_POSITIVE);
                    u = u_new;
                    r = r_new;
                    f = f_new;
                    mu = Some(damping * (1.0f64 / 3.0).max(1.0 - (2.0 * rho - 1.0).powi(3)));
                    nu = 2.0;
                    if relative <= settings.cost_tolerance {
                        return done(u, f, it, true, "relative cost decrease below tolerance");
                    }
                    break;
                }
                _ => {
                    damping *= nu;
                    nu *= 2.0;
                    if damping > 1e16 {
                        return done(
                            u,
                            f,
                            it,
                            true,
                            "no step lowers the cost (a minimum to working precision)",
                        );
                    }
                }
            }
        }
    }
    done(u, f, settings.max_iterations, false, "iteration limit reached")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rosenbrock as least squares: r = (10(u1 − u0²), 1 − u0), minimum at (1, 1).
    struct Rosenbrock;
    impl Problem for Rosenbrock {
        fn residuals(&self, u: &[f64]) -> Option<Vec<f64>> {
            Some(vec![10.0 * (u[1] - u[0] * u[0]), 1.0 - u[0]])
        }
        fn jacobian(&self, u: &[f64], _r: &[f64]) -> Option<Matrix> {
            Some(Matrix { rows: 2, cols: 2, data: vec![-20.0 * u[0], 10.0, -1.0, 0.0] })
        }
    }

    #[test]
    fn finds_the_rosenbrock_minimum() {
        let o = minimize(&Rosenbrock, &[-1.2, 1.0], &Settings::default()).expect("evaluates");
        assert!(o.converged, "{o:?}");
        assert!((o.u[0] - 1.0).abs() < 1e-8 && (o.u[1] - 1.0).abs() < 1e-8, "{o:?}");
    }

    #[test]
    fn inverse_of_a_badly_scaled_matrix() {
        let a = Matrix { rows: 2, cols: 2, data: vec![4e10, 1e3, 1e3, 1e-4] };
        let inv = spd_inverse(&a).expect("spd");
        // The 2 × 2 inverse in closed form: [d, −b; −c, a]/(ad − bc).
        let det = 4e10 * 1e-4 - 1e3 * 1e3;
        let exact = [1e-4 / det, -1e3 / det, -1e3 / det, 4e10 / det];
        for (k, x) in exact.iter().enumerate() {
            let got = inv.data[k];
            assert!((got - x).abs() <= 1e-12 * x.abs(), "{k}: {got} vs {x}");
        }
        let singular = Matrix { rows: 2, cols: 2, data: vec![1.0, 1.0, 1.0, 1.0] };
        assert!(spd_inverse(&singular).is_none());
    }
}
