//! The thesis's ring shear cases at full length (≥ 2 s of shearing, Sec. 3.3.2). Run with
//!
//!     cargo test --release -p granflow-cells --test ring_shear_thesis -- --ignored --nocapture --test-threads 1
//!
//! Table 3.3 case 1 takes about 80 s of one core (docs/ring-shear.md). Each case runs the
//! shipped config of `examples/dem/ring-shear/` and prints the comparison with the thesis's row.
//! What is asserted, and why:
//! - a steady state was found;
//! - the servo (Eq. 3.7) holds σz on the top plate within 1 % of the applied stress (Sec. 3.3.1:
//!   "Their difference is mostly less than 1%");
//! - τ from the bottom plate's torque agrees with τ from the top plate's (Eq. 3.9) within 2 %:
//!   with frictionless cylinders the torques must balance in a steady state;
//! - γ̇ (Eq. 3.10) within 3 % of the thesis's: ω_z was inferred from the thesis's γ̇ and H_s
//!   (the thesis gives no ω_z for this case), so this checks that the cell reaches the thesis's
//!   height;
//! - τ, e and Sa⁻¹ are printed against the thesis's and asserted only loosely, as a guard
//!   against regressions, with the bands of the measured difference (docs/ring-shear.md):
//!   τ within 15 % (granflow 9 % above), e within 5 % (3 % above).

use std::path::Path;

use granflow_cells::ring_shear::{RingShearCell, RingShearConfig};

fn config(name: &str) -> RingShearConfig {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/dem/ring-shear")
        .join(format!("{name}.toml"));
    let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    toml::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
#[ignore = "a full thesis case: about 80 s of one core in release"]
fn table_3_3_case_1() {
    let t = std::time::Instant::now();
    let mut cell = RingShearCell::new(config("table-3.3-1")).expect("cell");
    let s = cell.run_to_end().expect("run");
    // Table 3.3 case 1: τ = 512.96 Pa, γ̇ = 29.83 1/s, e = 0.922, Sa⁻¹ = 13.2.
    let (tau, rate, e, isa) = (512.96, 29.83, 0.922, 13.2);
    eprintln!(
        "table 3.3 case 1 ({:.0} s): tau = {:.2} ± {:.2} Pa (bottom {:.2}; thesis {tau}), shear rate = {:.3} ± {:.3} 1/s \
         (thesis {rate}), e = {:.4} ± {:.4} (thesis {e}), Sa^-1 = {:.3} ± {:.3} (thesis {isa}), sigma_z = {:.2} Pa \
         (applied {}), steady from {:.2} s",
        t.elapsed().as_secs_f64(),
        s.tau_xz.value,
        s.tau_xz.std_err,
        s.tau_xz_bottom.value,
        s.shear_rate.value,
        s.shear_rate.std_err,
        s.void_ratio.value,
        s.void_ratio.std_err,
        s.inverse_savage.value,
        s.inverse_savage.std_err,
        s.sigma_z.value,
        s.sigma_z_applied,
        s.steady_state_time
    );
    assert!(s.steady_state_found);
    assert!(s.sigma_z_deviation.abs() < 0.01, "{}", s.sigma_z_deviation);
    assert!(s.torque_mismatch.abs() < 0.02, "{}", s.torque_mismatch);
    assert!((s.shear_rate.value / rate - 1.0).abs() < 0.03, "{}", s.shear_rate.value);
    assert!((s.tau_xz.value / tau - 1.0).abs() < 0.15, "{}", s.tau_xz.value);
    assert!((s.void_ratio.value / e - 1.0).abs() < 0.05, "{}", s.void_ratio.value);
}
