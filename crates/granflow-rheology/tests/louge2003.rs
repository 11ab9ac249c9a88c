//! Louge (2003) as evaluated in the thesis (Sec. 6.2.3, Eq. 6.5): its granular temperature tends
//! to the Savage (1982) temperature (Eq. 6.2n) as the frictional stress vanishes.
//!
//! Independent reference: perturbation of the cubic. With s = √T, Eq. 6.5b divided by ρ reads
//! g5 s³ − g2 (γ̇d)² s − c = 0, c = μ_cs σz^f γ̇d/ρ. At c = 0 its positive root is s0 = γ̇d √(g2/g5)
//! (Savage 1982). Differentiating, ds/dc = 1/(3 g5 s0² − g2 (γ̇d)²) = 1/(2 g2 (γ̇d)²), so
//! T/T0 − 1 = 2 ds/s0 + O(c²) = μ_cs σz^f/(ρ g2 γ̇d s0) = τ^f/τ^{k/c}: the relative excess of
//! Louge's temperature equals the ratio of frictional to collisional shear stress, to first order.

mod common;

use common::{FRAMEWORK_GD, RHO};
use granflow_rheology::kinetic::solid_fraction;
use granflow_rheology::{CriticalStateLine, KineticParams, Louge2003, Savage1982};

const KT: KineticParams = KineticParams { max_solid_fraction: 0.61, restitution: 0.81 };

fn pair(gamma: f64) -> (Louge2003, Savage1982) {
    let csl = CriticalStateLine { gamma, lambda: 0.027, friction: 0.34 };
    (Louge2003 { kinetic: KT, critical_state: csl }, Savage1982 { kinetic: KT, critical_state: csl })
}

#[test]
fn louge_temperature_tends_to_savage_1982_as_frictional_stress_vanishes() {
    // Lower Γ by 0.027 (one decade of σz^f) at a time: σz^f → 0 at fixed (e, γ̇d).
    for &(e, gd) in &[(0.70, 0.0247), (0.75, 0.247), (0.80, 1.0), (0.66, 10.0)] {
        let mut previous = f64::INFINITY;
        for k in 0..18 {
            let (louge, savage) = pair(0.85 - 0.027 * k as f64);
            let tl = louge.temperature(e, gd, RHO).expect("T Louge");
            let ts = savage.state(e, gd, RHO).expect("Savage").granular_temperature.expect("T");
            let excess = tl / ts - 1.0;
            assert!(excess >= 0.0, "frictional work only adds fluctuation energy: {excess}");
            // Monotone until round-off (~1e-15) takes over.
            assert!(
                excess < previous || previous < 1e-12,
                "e = {e}, γ̇d = {gd}: excess {excess} did not fall (was {previous})"
            );
            previous = excess;
            // First-order perturbation: excess / (τf/τc) → 1 as σz^f → 0.
            let s = louge.state(e, gd, RHO).expect("state");
            let ratio = s.frictional_shear_stress.expect("τf") / s.collisional_shear_stress.expect("τc");
            if ratio < 1e-3 {
                // Second-order term is O(ratio): relative error ≤ 2·ratio, plus round-off of the
                // excess itself (~1e-16/ratio).
                let tol = 2.0 * ratio + 1e-13 / ratio;
                assert!((excess / ratio - 1.0).abs() < tol, "e = {e}, γ̇d = {gd}: {excess} vs {ratio}");
            }
        }
        assert!(previous < 1e-10, "after 18 decades of σz^f the excess is {previous}");
    }
}

#[test]
fn louge_temperature_is_the_positive_root_of_eq_6_5b() {
    // The residual of Eq. 6.5b evaluated from its printed form, at the model's T, over the grid.
    let (louge, _) = pair(0.85);
    for gd in FRAMEWORK_GD {
        for k in 0..=60 {
            let e = 0.645 + 0.01 * k as f64;
            let t = louge.temperature(e, gd, RHO).expect("T");
            let v = solid_fraction(e);
            let sigma_f = 10f64.powf((0.85 - e) / 0.027);
            let terms =
                [RHO * KT.g2(v) * t.sqrt() * gd * gd, 0.34 * sigma_f * gd, -RHO * KT.g5(v) * t.powf(1.5)];
            let scale = terms.iter().map(|x| x.abs()).fold(0.0, f64::max);
            let residual: f64 = terms.iter().sum();
            assert!(residual.abs() <= 1e-13 * scale, "e = {e}, γ̇d = {gd}: residual {residual} of {scale}");
            assert!(t > 0.0);
        }
    }
}
