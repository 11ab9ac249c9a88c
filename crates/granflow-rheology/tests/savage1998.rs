//! Savage (1998) as written in the thesis (Sec. 6.2.2, Eq. 6.4, Table 6.2).
//!
//! Independent reference: Eq. 6.4c–e evaluated as printed, with A and D separately (the thesis gives
//! them only as graphs of φ_cs, Sec. 6.2.2; docs/thesis-conventions.md, "A and D of Savage
//! (1998)"). The model takes only the product A·D; for any split of a product the printed equations
//! must give the model's T and μ = √(AD) (the thesis's own remark below Fig. 6.2).

mod common;

use std::f64::consts::PI;

use common::{FRAMEWORK_GD, RHO, linspace, model};
use granflow_rheology::kinetic::solid_fraction;
use granflow_rheology::{ModelKind, Rheology, Savage1998};
use proptest::prelude::*;

fn table_6_2() -> Savage1998 {
    match model("table-6.2", ModelKind::Savage1998) {
        Rheology::Savage1998(m) => m,
        other => panic!("{other:?}"),
    }
}

/// (T, τxz/σz) from Eq. 6.4b–e as printed, with separate A and D, at solid fraction v.
fn printed_eq_6_4(v: f64, vm: f64, a: f64, d: f64, gd: f64) -> (f64, f64) {
    let g = v * (16.0 - 7.0 * v) / (16.0 * (1.0 - v / vm).powi(2)); // Eq. 6.4b
    let beta = (1.0 + 2.0 * g) * a * PI.sqrt() / (g * (1.0 + PI / 8.0 * (g.powi(-2) + 2.0 / g + 1.0))); // 6.4e
    let t = a / (d * beta * beta) * gd * gd; // 6.4d
    let friction = a / (beta * t.sqrt()) * gd; // 6.4c: τ = A d σz γ̇/(β √T)
    (t, friction)
}

#[test]
fn friction_is_root_ad_and_temperature_matches_the_printed_equations() {
    let m = table_6_2();
    let ad = m.ad_product;
    for split in [0.05, 0.3, 1.0, 4.0] {
        let (a, d) = (split, ad / split);
        for gd in FRAMEWORK_GD {
            for e in linspace(0.55, 1.3, 75) {
                let s = m.state(e, gd, RHO).expect("state");
                let (t, mu) = printed_eq_6_4(solid_fraction(e), m.max_solid_fraction, a, d, gd);
                assert!((s.granular_temperature.expect("T") / t - 1.0).abs() < 1e-12, "T at e = {e}");
                assert!((mu / ad.sqrt() - 1.0).abs() < 1e-12, "printed μ at e = {e}");
                assert!((s.friction_coefficient() / ad.sqrt() - 1.0).abs() < 1e-14, "model μ at e = {e}");
            }
        }
    }
    // Table 6.2: φ_cs = 23° read as μ = tan 23° (docs/thesis-conventions.md, "A and D of Savage (1998)").
    assert!((m.friction_coefficient() - 23f64.to_radians().tan()).abs() < 1e-15);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]
    #[test]
    fn friction_is_root_ad_at_every_state(
        e in 0.54f64..20.0, log_gd in -4.0f64..2.0, ad in 0.01f64..2.0, vm in 0.5f64..0.74,
    ) {
        let m = Savage1998 { ad_product: ad, max_solid_fraction: vm, ..table_6_2() };
        prop_assume!(e > (1.0 - vm) / vm);
        let s = m.state(e, 10f64.powf(log_gd), RHO).expect("valid state");
        prop_assert!((s.tau_xz / s.sigma_z / ad.sqrt() - 1.0).abs() < 1e-13);
    }
}
