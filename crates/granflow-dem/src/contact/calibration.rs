//! Restitution delivered by a damped Hertz collision, and the damping that delivers a target.
//!
//! For Fn = max(0, K δ^{3/2} + α√(m K) δ^{1/4} δ̇) (Hertz spring, dashpot ∝ δ^{1/4}: Tsuji et al.
//! 1992, Powder Technol. 71:239) the scaling δ = L x, t = T τ with T² = m/(K L^{1/2}) turns the
//! collision into the parameter-free problem
//!
//! x'' = −max(0, x^{3/2} + α x^{1/4} x'),  x(0) = 0, x'(0) = 1,
//!
//! so the restitution ε = −x'(τ_end) depends on α only (not on the impact speed, mass or
//! stiffness). The PFC form of thesis Eq. 3.3 is this family with α = 2β√(3/2) (its C uses the
//! tangent stiffness (3/2)Kδ^{1/2}), which is why its delivered ε differs from the nominal one
//! (docs/thesis-conventions.md, "Damping of Eq. 3.3b with Hertz contacts"). [`tsuji_alpha`]
//! inverts ε(α) by bisection once per material pair.

use std::sync::Mutex;

/// Restitution delivered by the dimensionless damped Hertz collision with damping factor `alpha`
/// (≥ 0), the total normal force clamped at zero. Integrated with classical RK4, step 2·10⁻⁵ of
/// the dimensionless time (the elastic contact lasts ≈ 3.22), crossing interpolated linearly.
pub fn delivered_restitution(alpha: f64) -> f64 {
    delivered_restitution_with_step(alpha, 2e-5)
}

fn delivered_restitution_with_step(alpha: f64, h: f64) -> f64 {
    let acc = |x: f64, v: f64| -> f64 {
        if x <= 0.0 {
            return 0.0;
        }
        let f = x * x.sqrt() + alpha * x.sqrt().sqrt() * v;
        -f.max(0.0)
    };
    let (mut x, mut v) = (0.0f64, 1.0f64);
    // During approach (v > 0) the force is positive, so every collision ends; the bound is a
    // guard far beyond any contact duration.
    for _ in 0..20_000_000 {
        let (k1x, k1v) = (v, acc(x, v));
        let (k2x, k2v) = (v + 0.5 * h * k1v, acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
        let (k3x, k3v) = (v + 0.5 * h * k2v, acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
        let (k4x, k4v) = (v + h * k3v, acc(x + h * k3x, v + h * k3v));
        let xn = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        let vn = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        if xn <= 0.0 && vn < 0.0 {
            let w = x / (x - xn);
            return -(v + w * (vn - v));
        }
        x = xn;
        v = vn;
    }
    0.0
}

static CACHE: Mutex<Vec<(u64, f64)>> = Mutex::new(Vec::new());

/// The damping factor α for which a binary Hertz collision with the δ^{1/4} dashpot delivers
/// the restitution `restitution` ∈ (0, 1] (α = 0 for ε = 1). Bisection on the monotone map
/// [`delivered_restitution`] to a relative width of 10⁻¹⁰; results are cached per ε.
pub fn tsuji_alpha(restitution: f64) -> f64 {
    if restitution >= 1.0 {
        return 0.0;
    }
    let key = restitution.to_bits();
    if let Ok(c) = CACHE.lock()
        && let Some(&(_, a)) = c.iter().find(|(k, _)| *k == key)
    {
        return a;
    }
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    while delivered_restitution(hi) > restitution && hi < 1e6 {
        lo = hi;
        hi *= 2.0;
    }
    while hi - lo > 1e-10 * hi {
        let mid = 0.5 * (lo + hi);
        if delivered_restitution(mid) > restitution {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let a = 0.5 * (lo + hi);
    if let Ok(mut c) = CACHE.lock() {
        c.push((key, a));
    }
    a
}

/// Restitution that the PFC form (thesis Eq. 3.3 with the tangent normal stiffness) delivers
/// in a binary Hertz collision for the nominal `restitution`: ε(α = 2β√(3/2)).
pub fn pfc_delivered_restitution(restitution: f64) -> f64 {
    delivered_restitution(2.0 * super::hertz::pfc_damping_ratio(restitution) * 1.5f64.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn elastic_collision_returns_unit_restitution() {
        let e = delivered_restitution(0.0);
        assert!((e - 1.0).abs() < 1e-9, "{e}");
    }

    #[test]
    fn calibration_inverts_the_map() {
        for eps in [0.1, 0.5, 0.75, 0.9] {
            let a = tsuji_alpha(eps);
            assert!((delivered_restitution(a) - eps).abs() < 1e-8, "{eps}");
        }
    }
}
