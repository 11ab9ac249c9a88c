//! The thesis's plane-shear cases at full length (≥ 4 s of shearing each, 1.5–3 minutes of one
//! core per case). Run with
//!
//!     cargo test --release -p granflow-cells --test plane_shear_thesis -- --ignored --nocapture --test-threads 1
//!
//! Each case runs the shipped config of `examples/dem/` and prints the comparison with the
//! thesis's table row; docs/plane-shear.md records the results. What is asserted:
//! - a steady state was found;
//! - the servo holds σz on the top layer within 1.5 % of the applied stress, and the
//!   measurement region's σz (contact + kinetic, Eq. 3.5) agrees with it within 3 % — the
//!   thesis's own figures (Sec. 3.2.3);
//! - the shear rate is within 3 % of the thesis's: the bottom velocities were chosen from
//!   earlier runs to give the thesis's shear rate (the thesis gives no wall velocity;
//!   docs/plane-shear.md), so this checks that the configs still produce their state;
//! - the inverse Savage number Sa⁻¹ = σz/(ρ (γ̇d)²) (Eq. 3.8) of the thesis's table row within
//!   3 combined standard errors, the thesis's own error taken equal to granflow's (the thesis
//!   quotes none; its averaging window, ≥ 4 s of steady shearing in Sec. 3.2.3, is as long as
//!   granflow's, so its noise is of the same size): |Sa⁻¹ − Sa⁻¹_thesis| < 3 √2 SE. With σz
//!   prescribed and γ̇ matched, this tests that the steady state at that γ̇ carries the thesis's
//!   σz in the measurement region (σz = Sa⁻¹ ρ (γ̇d)²), i.e. the stress–shear-rate relation;
//! - quasi-static: μ within 0.02 of the thesis's critical-state μcs = 0.34 and e within 0.03 of
//!   its critical state line e_cs = 0.85 − 0.027 log10 σz (Tables 6.1, 6.3; Eq. 6.3a). The
//!   thesis quotes no uncertainty for its fitted line; μcs = 0.34 and Γ = 0.85 are printed to
//!   two decimals (±0.005), and the bands are four (μ) and six (e) times that rounding, an
//!   allowance for the scatter of the points it was fitted to, which the thesis does not give;
//! - Bagnold scaling: d = 1 mm and d = 40 mm at the same dimensionless state give the same
//!   void ratio, Sa⁻¹ and μ within three combined standard errors.
//!
//! The void ratio is printed against the thesis's but not asserted: it comes out below the
//! thesis's (docs/plane-shear.md, "Against the thesis").

use std::path::Path;

use granflow_cells::plane_shear::{PlaneShearCell, PlaneShearConfig, Summary};

fn config(name: &str) -> PlaneShearConfig {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/dem").join(format!("{name}.toml"));
    let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    toml::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn run(cfg: PlaneShearConfig) -> Summary {
    let t = std::time::Instant::now();
    let mut cell = PlaneShearCell::new(cfg).expect("cell");
    let s = cell.run_to_end().expect("run");
    eprintln!(
        "  {:.0} s wall, {:.2} s shearing, steady from {:.2} s",
        t.elapsed().as_secs_f64(),
        s.shearing_time,
        s.steady_state_time
    );
    s
}

fn report(name: &str, s: &Summary, thesis: (f64, f64, f64)) {
    eprintln!(
        "{name}: e = {:.4} ± {:.4} (sphere {:.4}, cell {:.4}; thesis {}), shear rate = {:.3} ± {:.3} 1/s (thesis {}), Sa^-1 = {:.3} ± {:.3} (thesis {}), mu = {:.4} ± {:.4}, T = {:.4e} m2/s2, CN = {:.3}, SF = {:.3}",
        s.void_ratio.value,
        s.void_ratio.std_err,
        s.void_ratio_sphere.value,
        s.void_ratio_cell.value,
        thesis.0,
        s.shear_rate.value,
        s.shear_rate.std_err,
        thesis.1,
        s.inverse_savage.value,
        s.inverse_savage.std_err,
        thesis.2,
        s.mu.value,
        s.mu.std_err,
        s.granular_temperature.value,
        s.coordination_number.value,
        s.sliding_fraction.value
    );
    eprintln!(
        "  sigma_z applied {} Pa, top layer {:.1} ± {:.1}, bottom {:.1} ± {:.1}, region {:.1} ± {:.1} (kinetic {:.1})",
        s.sigma_z_applied,
        s.sigma_z_wall.value,
        s.sigma_z_wall.std_err,
        s.sigma_z_bottom.value,
        s.sigma_z_bottom.std_err,
        s.sigma_z.value,
        s.sigma_z.std_err,
        s.sigma_z_kinetic.value
    );
}

/// The thesis's consistency figures (Sec. 3.2.3), the state the config was set up for, and the
/// thesis's Sa⁻¹ (`thesis` = (e, γ̇, Sa⁻¹) of the table row).
fn check(s: &Summary, thesis: (f64, f64, f64)) {
    let (_, shear_rate, inverse_savage) = thesis;
    assert!(s.steady_state_found, "no steady state");
    let servo = s.sigma_z_wall.value / s.sigma_z_applied - 1.0;
    assert!(servo.abs() < 0.015, "servo: top-layer sigma_z off by {:.2} %", 100.0 * servo);
    let region = s.sigma_z.value / s.sigma_z_wall.value - 1.0;
    assert!(region.abs() < 0.03, "region vs wall sigma_z: {:.2} %", 100.0 * region);
    let rate = s.shear_rate.value / shear_rate - 1.0;
    assert!(rate.abs() < 0.03, "shear rate {:.3} vs {shear_rate}: {:.2} %", s.shear_rate.value, 100.0 * rate);
    let band = 3.0 * std::f64::consts::SQRT_2 * s.inverse_savage.std_err;
    let off = s.inverse_savage.value - inverse_savage;
    eprintln!("  Sa^-1 off the thesis by {off:.3} ({:.2} standard errors)", off / s.inverse_savage.std_err);
    assert!(
        off.abs() < band,
        "Sa^-1 = {} ± {} vs thesis {inverse_savage}: off by more than 3 sqrt(2) SE = {band}",
        s.inverse_savage.value,
        s.inverse_savage.std_err
    );
}

#[test]
#[ignore = "full thesis case, ~2 minutes"]
fn table_3_2_case_c() {
    let s = run(config("table-3.2-C"));
    let thesis = (0.999, 9.537, 6.175);
    report("Table 3.2 C", &s, thesis);
    check(&s, thesis);
}

#[test]
#[ignore = "full thesis case, ~2 minutes"]
fn table_3_2_case_b() {
    let s = run(config("table-3.2-B"));
    let thesis = (0.999, 380.1, 6.008);
    report("Table 3.2 B", &s, thesis);
    check(&s, thesis);
}

#[test]
#[ignore = "full thesis case, ~3 minutes"]
fn table_4_1_case_e() {
    let s = run(config("table-4.1-E"));
    let thesis = (0.985, 49.52, 5.797);
    report("Table 4.1 E", &s, thesis);
    check(&s, thesis);
}

#[test]
#[ignore = "full thesis case, ~3 minutes"]
fn table_4_1_case_f() {
    let s = run(config("table-4.1-F"));
    let thesis = (0.988, 31.97, 5.795);
    report("Table 4.1 F", &s, thesis);
    check(&s, thesis);
}

#[test]
#[ignore = "full quasi-static case, ~1.5 minutes"]
fn quasi_static_friction_is_the_critical_state_friction() {
    let s = run(config("quasi-static"));
    report("quasi-static", &s, (f64::NAN, f64::NAN, f64::NAN));
    assert!(s.steady_state_found);
    assert!((s.sigma_z_wall.value / s.sigma_z_applied - 1.0).abs() < 0.015);
    assert!((s.sigma_z.value / s.sigma_z_wall.value - 1.0).abs() < 0.03);
    assert!(s.inertial_number.value < 0.02, "I = {}: not quasi-static", s.inertial_number.value);
    // The thesis's critical state line of the polystyrene beads, fitted to its simulations
    // (Tables 6.1 and 6.3: Γ = 0.85, λ = 0.027, μcs = 0.34): μ within 0.02 of μcs and e within
    // 0.03 of e_cs(σz) = Γ − λ log10 σz (Eq. 6.3a; 0.715 at 100 kPa).
    let csl = granflow_rheology::presets::preset("table-6.3").expect("preset").critical_state;
    assert!(
        (s.mu.value - csl.friction).abs() < 0.02,
        "mu = {} ± {} vs {}",
        s.mu.value,
        s.mu.std_err,
        csl.friction
    );
    let ecs = csl.critical_void_ratio(s.sigma_z.value).expect("e_cs");
    eprintln!("  e_cs(sigma_z) = {ecs:.4} (Eq. 6.3a, Table 6.3)");
    assert!((s.void_ratio.value - ecs).abs() < 0.03, "e = {} vs e_cs = {ecs}", s.void_ratio.value);
}

/// Case C at d = 40 mm and the same experiment at d = 1 mm (all times / 40): the same
/// dimensionless state within the statistics (the trajectories differ by round-off, which
/// the flow amplifies; `plane_shear.rs` checks exact similarity for a power-of-four ratio).
#[test]
#[ignore = "two full cases, ~4 minutes"]
fn bagnold_scaling_1mm_vs_40mm() {
    let c = config("table-3.2-C");
    let mut b = c.clone();
    let k = 0.001 / c.cell.diameter;
    b.cell.diameter = 0.001;
    b.shear.min_shear_time *= k;
    b.shear.min_average_time *= k;
    b.shear.max_shear_time = c.shear.max_shear_time.map(|t| t * k);
    let sc = run(c);
    let sb = run(b);
    report("d = 40 mm", &sc, (0.999, 9.537, 6.175));
    report("d = 1 mm", &sb, (0.999, 380.1, 6.008));
    for (name, x, ex, y, ey) in [
        (
            "void_ratio",
            sc.void_ratio.value,
            sc.void_ratio.std_err,
            sb.void_ratio.value,
            sb.void_ratio.std_err,
        ),
        (
            "inverse_savage",
            sc.inverse_savage.value,
            sc.inverse_savage.std_err,
            sb.inverse_savage.value,
            sb.inverse_savage.std_err,
        ),
        ("mu", sc.mu.value, sc.mu.std_err, sb.mu.value, sb.mu.std_err),
        (
            "shear_velocity",
            sc.shear_velocity.value,
            sc.shear_velocity.std_err,
            sb.shear_velocity.value,
            sb.shear_velocity.std_err,
        ),
    ] {
        let z = (x - y).abs() / (ex * ex + ey * ey).sqrt();
        eprintln!("  {name}: {x:.4} ± {ex:.4} vs {y:.4} ± {ey:.4} ({z:.2} standard errors)");
        assert!(z < 3.0, "{name} differs by {z:.1} standard errors");
    }
}
