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
//!   earlier runs to give the thesis's shear rate (docs/plane-shear.md), so this checks that the
//!   configs still produce their state, not the physics;
//! - quasi-static: μ within 0.02 of the thesis's critical-state μcs = 0.34 and e within 0.03 of
//!   its critical state line e_cs = 0.85 − 0.027 log10 σz (Tables 6.1, 6.3; Eq. 6.3a);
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
        s.void_ratio,
        s.void_ratio_err,
        s.void_ratio_sphere,
        s.void_ratio_cell,
        thesis.0,
        s.shear_rate,
        s.shear_rate_err,
        thesis.1,
        s.inverse_savage,
        s.inverse_savage_err,
        thesis.2,
        s.mu,
        s.mu_err,
        s.granular_temperature,
        s.coordination_number,
        s.sliding_fraction
    );
    eprintln!(
        "  sigma_z applied {} Pa, top layer {:.1} ± {:.1}, bottom {:.1} ± {:.1}, region {:.1} ± {:.1} (kinetic {:.1})",
        s.sigma_z_applied,
        s.sigma_z_wall,
        s.sigma_z_wall_err,
        s.sigma_z_bottom,
        s.sigma_z_bottom_err,
        s.sigma_z,
        s.sigma_z_err,
        s.sigma_z_kinetic
    );
}

/// The thesis's consistency figures (Sec. 3.2.3) and the state the config was set up for.
fn check(s: &Summary, shear_rate: f64) {
    assert!(s.steady_state_found, "no steady state");
    let servo = s.sigma_z_wall / s.sigma_z_applied - 1.0;
    assert!(servo.abs() < 0.015, "servo: top-layer sigma_z off by {:.2} %", 100.0 * servo);
    let region = s.sigma_z / s.sigma_z_wall - 1.0;
    assert!(region.abs() < 0.03, "region vs wall sigma_z: {:.2} %", 100.0 * region);
    let rate = s.shear_rate / shear_rate - 1.0;
    assert!(rate.abs() < 0.03, "shear rate {:.3} vs {shear_rate}: {:.2} %", s.shear_rate, 100.0 * rate);
}

#[test]
#[ignore = "full thesis case, ~2 minutes"]
fn table_3_2_case_c() {
    let s = run(config("table-3.2-C"));
    report("Table 3.2 C", &s, (0.999, 9.537, 6.175));
    check(&s, 9.537);
}

#[test]
#[ignore = "full thesis case, ~2 minutes"]
fn table_3_2_case_b() {
    let s = run(config("table-3.2-B"));
    report("Table 3.2 B", &s, (0.999, 380.1, 6.008));
    check(&s, 380.1);
}

#[test]
#[ignore = "full thesis case, ~3 minutes"]
fn table_4_1_case_e() {
    let s = run(config("table-4.1-E"));
    report("Table 4.1 E", &s, (0.985, 49.52, 5.797));
    check(&s, 49.52);
}

#[test]
#[ignore = "full thesis case, ~3 minutes"]
fn table_4_1_case_f() {
    let s = run(config("table-4.1-F"));
    report("Table 4.1 F", &s, (0.988, 31.97, 5.795));
    check(&s, 31.97);
}

#[test]
#[ignore = "full quasi-static case, ~1.5 minutes"]
fn quasi_static_friction_is_the_critical_state_friction() {
    let s = run(config("quasi-static"));
    report("quasi-static", &s, (f64::NAN, f64::NAN, f64::NAN));
    assert!(s.steady_state_found);
    assert!((s.sigma_z_wall / s.sigma_z_applied - 1.0).abs() < 0.015);
    assert!((s.sigma_z / s.sigma_z_wall - 1.0).abs() < 0.03);
    assert!(s.inertial_number < 0.02, "I = {}: not quasi-static", s.inertial_number);
    // The thesis's critical state line of the polystyrene beads, fitted to its simulations
    // (Tables 6.1 and 6.3: Γ = 0.85, λ = 0.027, μcs = 0.34): μ within 0.02 of μcs and e within
    // 0.03 of e_cs(σz) = Γ − λ log10 σz (Eq. 6.3a; 0.715 at 100 kPa).
    let csl = granflow_rheology::presets::preset("table-6.3").expect("preset").critical_state;
    assert!((s.mu - csl.friction).abs() < 0.02, "mu = {} ± {} vs {}", s.mu, s.mu_err, csl.friction);
    let ecs = csl.critical_void_ratio(s.sigma_z).expect("e_cs");
    eprintln!("  e_cs(sigma_z) = {ecs:.4} (Eq. 6.3a, Table 6.3)");
    assert!((s.void_ratio - ecs).abs() < 0.03, "e = {} vs e_cs = {ecs}", s.void_ratio);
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
        ("void_ratio", sc.void_ratio, sc.void_ratio_err, sb.void_ratio, sb.void_ratio_err),
        (
            "inverse_savage",
            sc.inverse_savage,
            sc.inverse_savage_err,
            sb.inverse_savage,
            sb.inverse_savage_err,
        ),
        ("mu", sc.mu, sc.mu_err, sb.mu, sb.mu_err),
        (
            "shear_velocity",
            sc.shear_velocity,
            sc.shear_velocity_err,
            sb.shear_velocity,
            sb.shear_velocity_err,
        ),
    ] {
        let z = (x - y).abs() / (ex * ex + ey * ey).sqrt();
        eprintln!("  {name}: {x:.4} ± {ex:.4} vs {y:.4} ± {ey:.4} ({z:.2} standard errors)");
        assert!(z < 3.0, "{name} differs by {z:.1} standard errors");
    }
}
