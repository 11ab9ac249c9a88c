//! The plane-shear cell (thesis Sec. 3.2, App. A.1, A.3): fast checks for the default suite.
//!
//! The full thesis cases (Tables 3.2 and 4.1, ≥ 4 s of shearing each) are in
//! `plane_shear_thesis.rs`, behind `#[ignore]`.

use granflow_cells::plane_shear::{
    ControlMode, Observables, Phase, PlaneShearCell, PlaneShearConfig, SUMMARY_KEYS,
};

/// A small, short cell: 5d × 5d (231 flowing spheres, the App. A.1 fill), 1000-step ramp
/// increments, `shear` seconds at the full velocity.
fn small(d: f64, sigma: f64, v: f64, shear: f64) -> PlaneShearConfig {
    let mut c = PlaneShearConfig::new(d, sigma, v);
    c.cell.cells_x = 5;
    c.cell.cells_y = 5;
    c.cell.particles = 231;
    c.shear.increment_steps = 1000;
    c.shear.min_shear_time = shear;
    c.shear.min_average_time = 0.5 * shear;
    c.shear.max_shear_time = Some(shear);
    c
}

/// Exact similarity (thesis Table 3.2 B vs C, "Bagnold scaling"): with Hertz contacts, no
/// gravity, σz and the material fixed, a cell of diameter λd sheared at the same bottom velocity
/// with all times × λ is the same dimensionless experiment (the Rayleigh step ∝ d, Hertz forces
/// ∝ d², masses ∝ d³, damping √(m k) ∝ d², so velocities, stresses and void ratios are
/// unchanged and shear rates scale as 1/d). For λ a power of 4 every floating-point operation
/// of the engine, the servo and the measurements scales exactly (products, quotients and square
/// roots of powers of two), so the dimensionless records must agree bit for bit: any missing
/// or wrong unit conversion anywhere shows up as a difference.
#[test]
fn bagnold_similarity_is_exact_for_a_power_of_four_size_ratio() {
    let lambda = 1.0 / 64.0;
    let a = small(0.04, 984.0, 6.0, 0.03);
    let mut b = small(0.04 * lambda, 984.0, 6.0, 0.03 * lambda);
    b.shear.min_average_time = a.shear.min_average_time * lambda;
    let mut ca = PlaneShearCell::new(a).expect("cell a");
    let mut cb = PlaneShearCell::new(b).expect("cell b");
    let sa = ca.run_to_end().expect("run a");
    let sb = cb.run_to_end().expect("run b");
    assert_eq!(ca.sim.step_count(), cb.sim.step_count());
    assert_eq!(ca.sim.time_step() * lambda, cb.sim.time_step());
    let (ra, rb) = (ca.records(), cb.records());
    assert_eq!(ra.len(), rb.len());
    assert!(ra.iter().any(|r| r.phase == Phase::Shearing));
    // Scale of each observable under lengths × λ (see `Observables`).
    let scale = |name: &str| -> f64 {
        match name {
            "top_height" => lambda,
            "shear_rate_region" => 1.0 / lambda,
            "kinetic_energy" => lambda.powi(3),
            _ => 1.0,
        }
    };
    for (x, y) in ra.iter().zip(rb) {
        assert_eq!(x.time * lambda, y.time);
        for ((name, u), v) in Observables::NAMES.iter().zip(x.obs.values()).zip(y.obs.values()) {
            assert!(u * scale(name) == v, "{name} at t = {}: {u} (d = 40 mm) vs {v} (d = 0.625 mm)", x.time);
        }
    }
    // The summaries' dimensionless numbers agree exactly too.
    for (name, u, v) in [
        ("void_ratio", sa.void_ratio.value, sb.void_ratio.value),
        ("sigma_z", sa.sigma_z.value, sb.sigma_z.value),
        ("mu", sa.mu.value, sb.mu.value),
        ("shear_velocity", sa.shear_velocity.value, sb.shear_velocity.value),
        ("inverse_savage", sa.inverse_savage.value, sb.inverse_savage.value),
        ("inertial_number", sa.inertial_number.value, sb.inertial_number.value),
        ("granular_temperature", sa.granular_temperature.value, sb.granular_temperature.value),
        ("coordination_number", sa.coordination_number.value, sb.coordination_number.value),
    ] {
        assert!(u == v, "{name}: {u} vs {v}");
    }
    assert!(sa.shear_rate.value / lambda == sb.shear_rate.value);
}

/// A checkpoint restores the cell (engine, servo, records, accumulators) bit for bit.
#[test]
fn checkpoint_restores_the_cell_bit_for_bit() {
    let cfg = small(0.04, 984.0, 6.0, 0.05);
    let mut a = PlaneShearCell::new(cfg).expect("cell");
    // Stop inside the ramp, in the middle of a record.
    a.advance(4000 + 5000 + 1500 + 37).expect("advance");
    assert_eq!(a.phase(), Phase::Ramp);
    let bytes = a.to_checkpoint(b"caller").expect("save");
    let (mut b, extra) = PlaneShearCell::from_checkpoint(&bytes).expect("restore");
    assert_eq!(extra, b"caller");
    let sa = a.run_to_end().expect("a");
    let sb = b.run_to_end().expect("b");
    assert_eq!(a.records(), b.records());
    assert_eq!(a.sim.particles.position, b.sim.particles.position);
    assert_eq!(sa, sb);
}

/// Volume control: after the ramp the gap is fixed at the prescribed cell void ratio
/// (App. A.1 `Void_R`) and stays there.
#[test]
fn volume_control_holds_the_prescribed_void_ratio() {
    let mut cfg = small(0.04, 984.0, 6.0, 0.05);
    cfg.control.mode = ControlMode::Volume;
    cfg.control.void_ratio = Some(0.9);
    let mut cell = PlaneShearCell::new(cfg).expect("cell");
    let s = cell.run_to_end().expect("run");
    let shear: Vec<_> = cell.records().iter().filter(|r| r.phase == Phase::Shearing).collect();
    assert!(!shear.is_empty());
    for r in &shear {
        // The ramp moves the layer at constant speed for an exact number of steps: the gap is
        // reached to round-off (relative 1e-12 of the height).
        assert!((r.obs.void_ratio_cell - 0.9).abs() < 1e-9, "{}", r.obs.void_ratio_cell);
    }
    assert!((s.void_ratio_cell.value - 0.9).abs() < 1e-9);
    assert_eq!(s.void_ratio_cell.std_err, s.void_ratio_cell.std_err.abs());
}

/// Every measured quantity comes out finite, in range and with an error.
#[test]
fn summary_is_complete_and_in_range() {
    let cfg = small(0.04, 984.0, 6.0, 0.1);
    let mut cell = PlaneShearCell::new(cfg).expect("cell");
    let s = cell.run_to_end().expect("run");
    let v = serde_json::to_value(&s).expect("json");
    let m = v.as_object().expect("object");
    for key in SUMMARY_KEYS {
        let x = m[key].as_f64().unwrap_or(f64::NAN);
        let e = m[&format!("{key}_err")].as_f64().unwrap_or(f64::NAN);
        assert!(x.is_finite() && e.is_finite() && e >= 0.0, "{key} = {x} ± {e}");
    }
    assert!(s.void_ratio.value > 0.3 && s.void_ratio.value < 3.0);
    assert!(s.mu.value > 0.0 && s.mu.value < 1.0);
    assert!(s.shear_rate.value > 0.0);
    assert!((0.0..=1.0).contains(&s.sliding_fraction.value));
    assert!(s.steady_state_time >= 0.0 && s.simulated_time > s.shearing_time);
    // γ̇d and the dimensionless groups follow their definitions (Eq. 3.8).
    assert!((s.shear_velocity.value - s.shear_rate.value * 0.04).abs() < 1e-12 * s.shear_velocity.value);
    let sa = s.sigma_z.value / (1095.0 * s.shear_velocity.value * s.shear_velocity.value);
    assert!((s.inverse_savage.value / sa - 1.0).abs() < 1e-12);
    assert!((s.inertial_number.value - sa.powf(-0.5)).abs() < 1e-12);
}

/// Dense (quasi-static) flow at σz = 100 kPa, where the stress is carried by enduring contacts
/// and its average converges within a short run: the servo holds σz on the top layer within
/// 1.5 % and the region's σz (contact + kinetic) agrees with it within 3 % — the thesis's own
/// figures (Sec. 3.2.3). (The collisional cases need seconds of averaging for the same
/// figures: `plane_shear_thesis.rs`.)
#[test]
fn servo_and_region_stress_agree_in_dense_flow() {
    let mut cell = PlaneShearCell::new(small(0.04, 1e5, 1.0, 0.3)).expect("cell");
    let s = cell.run_to_end().expect("run");
    let servo = s.sigma_z_wall.value / 1e5 - 1.0;
    let region = s.sigma_z.value / s.sigma_z_wall.value - 1.0;
    let bottom = s.sigma_z_bottom.value / s.sigma_z_wall.value - 1.0;
    assert!(servo.abs() < 0.015, "top layer {:.1} Pa", s.sigma_z_wall.value);
    assert!(region.abs() < 0.03, "region {:.1} Pa vs wall {:.1} Pa", s.sigma_z.value, s.sigma_z_wall.value);
    assert!(
        bottom.abs() < 0.03,
        "bottom {:.1} Pa vs top {:.1} Pa",
        s.sigma_z_bottom.value,
        s.sigma_z_wall.value
    );
    // Shear stress: the bottom layer's drag equals the region's τxz (x-momentum balance).
    let tau = s.tau_xz.value / s.tau_xz_wall.value - 1.0;
    assert!(tau.abs() < 0.03, "tau region {:.1} vs wall {:.1}", s.tau_xz.value, s.tau_xz_wall.value);
    assert!(s.mu.value > 0.2 && s.mu.value < 0.5, "mu = {}", s.mu.value);
}
