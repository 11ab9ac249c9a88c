//! Finite but absurd plane-shear configs (the "absurd config" sweep): each is refused up front
//! by an error naming the key and its valid range (never a panic, an abort, a hang or a run
//! that silently ignores the value), and an emptied measurement region stops the run instead
//! of writing NaN or infinite records.

use granflow_cells::plane_shear::{ControlMode, PlaneShearCell, PlaneShearConfig};
use granflow_dem::contact::HertzDamping;

/// Table 3.2 C (d = 40 mm, σz = 984 Pa, 6.29 m/s).
fn table_c() -> PlaneShearConfig {
    PlaneShearConfig::new(0.04, 984.0, 6.29)
}

fn refused(c: &PlaneShearConfig) -> String {
    c.validate().expect_err("an absurd value must be refused").to_string()
}

#[test]
fn the_shipped_plane_shear_examples_validate() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/dem/");
    for name in [
        "table-3.2-B.toml",
        "table-3.2-C.toml",
        "table-4.1-E.toml",
        "table-4.1-F.toml",
        "quasi-static.toml",
        "plane-shear-1300pa.toml",
    ] {
        let text = std::fs::read_to_string(format!("{dir}{name}")).expect("example");
        let c: PlaneShearConfig = toml::from_str(&text).expect("parse");
        c.validate().unwrap_or_else(|e| panic!("{name}: {e}"));
    }
    table_c().validate().expect("table C");
}

/// Sweep finding 1: cell.height = 1e308 panicked (capacity overflow).
#[test]
fn cell_height_is_capped_at_ten_thousand_diameters() {
    let mut c = table_c();
    c.cell.height = 1e308;
    let e = refused(&c);
    assert!(e.contains("cell.height") && e.contains("10000"), "{e}");
}

/// Sweep finding 3: cell.cells_x = 2³² aborted on a failed allocation.
#[test]
fn cells_x_and_cells_y_are_capped_before_allocation() {
    let mut c = table_c();
    c.cell.cells_x = 4_294_967_296;
    let e = refused(&c);
    assert!(e.contains("cell.cells_x") && e.contains("[3, 1000]"), "{e}");
    let mut c = table_c();
    c.cell.cells_y = 1001;
    assert!(refused(&c).contains("cell.cells_y"));
    let mut c = table_c();
    (c.cell.cells_x, c.cell.cells_y) = (1000, 1000);
    let e = refused(&c);
    assert!(e.contains("cell.cells_x × cell.cells_y") && e.contains("100000"), "{e}");
}

/// Sweep finding 2: control.void_ratio = 1e308 (volume control) panicked.
#[test]
fn volume_control_void_ratio_is_capped_at_ten() {
    let mut c = table_c();
    c.control.mode = ControlMode::Volume;
    c.control.void_ratio = Some(1e308);
    let e = refused(&c);
    assert!(e.contains("control.void_ratio") && e.contains("(0, 10]"), "{e}");
    c.control.void_ratio = Some(0.9);
    c.validate().expect("e = 0.9");
}

/// Sweep finding 4 (plane-shear side): calibrated damping with a tiny restitution hung.
#[test]
fn calibrated_damping_needs_a_restitution_of_at_least_one_percent() {
    let mut c = table_c();
    c.contact.damping = HertzDamping::Calibrated;
    c.material.restitution = 1e-300;
    let e = refused(&c);
    assert!(e.contains("material.restitution") && e.contains("[0.01, 1]"), "{e}");
}

/// Sweep finding 16: bottom_velocity = 1e308 was recorded but never acted.
#[test]
fn bottom_velocity_beyond_a_tenth_of_a_diameter_per_step_is_refused() {
    let mut c = table_c();
    (c.cell.cells_x, c.cell.cells_y, c.cell.particles) = (5, 5, 231);
    c.shear.bottom_velocity = 1e308;
    let e = match PlaneShearCell::new(c) {
        Ok(_) => panic!("refused"),
        Err(e) => e.to_string(),
    };
    assert!(e.contains("shear.bottom_velocity") && e.contains("0.1 d/Δt"), "{e}");
}

/// Sweep finding 17: bottom_velocity = 1e-300 never sheared the cell.
#[test]
fn bottom_velocity_must_move_the_bottom_by_a_hundredth_of_a_diameter() {
    let mut c = table_c();
    c.shear.bottom_velocity = -1e-300;
    let e = refused(&c);
    assert!(e.contains("shear.bottom_velocity") && e.contains("0.01 d"), "{e}");
}

/// Sweep finding 18: σz = 1e-300 Pa was accepted.
#[test]
fn sigma_z_is_bounded_by_a_millipascal_and_a_tenth_of_the_modulus() {
    for s in [1e-300, 1e308, 4e8] {
        let mut c = table_c();
        c.control.sigma_z = s;
        let e = refused(&c);
        assert!(e.contains("control.sigma_z") && e.contains("[0.001, 325000000] Pa"), "{s}: {e}");
    }
}

/// Sweep finding 19: an averaging window longer than the longest run was accepted.
#[test]
fn min_average_time_must_fit_into_max_shear_time() {
    let mut c = table_c();
    c.shear.min_average_time = 1e308;
    let e = refused(&c);
    assert!(e.contains("shear.min_average_time") && e.contains("(0, 16] s"), "{e}");
    c.shear.min_average_time = 16.0;
    c.validate().expect("the whole run is a valid window");
}

/// Sweep finding 20: relaxation_factor = 1e-300 switched the servo off.
#[test]
fn servo_relaxation_factor_has_a_floor() {
    let mut c = table_c();
    c.control.servo.relaxation_factor = 1e-300;
    let e = refused(&c);
    assert!(e.contains("control.servo.relaxation_factor") && e.contains("[0.001, 2)"), "{e}");
}

/// Sweep finding 21: drift.z and drift.relative_tolerance = 1e308 made every test pass.
#[test]
fn drift_test_parameters_are_bounded() {
    let mut c = table_c();
    c.measure.drift.z = 1e308;
    let e = refused(&c);
    assert!(e.contains("measure.drift.z") && e.contains("(0, 10]"), "{e}");
    for r in [1e308, 1e-300, 0.0] {
        let mut c = table_c();
        c.measure.drift.relative_tolerance = r;
        let e = refused(&c);
        assert!(e.contains("measure.drift.relative_tolerance") && e.contains("[1e-9, 1]"), "{r}: {e}");
    }
}

/// Sweep finding 23: with too few spheres the consolidated packing left the measurement region
/// empty and timeseries.csv got NaN and -inf rows. The run now stops with an error naming the
/// keys, and every record taken before is finite.
#[test]
fn an_emptied_measurement_region_stops_the_run() {
    let mut c = table_c();
    (c.cell.cells_x, c.cell.cells_y, c.cell.particles) = (3, 3, 12);
    c.measure.region_margin = 3.0;
    (c.procedure.growth_stages, c.procedure.growth_steps) = (1, 10);
    c.procedure.consolidation_steps = 1_000_000;
    (c.measure.sample_every, c.measure.record_samples) = (1, 1);
    let mut cell = PlaneShearCell::new(c).expect("cell");
    let e = cell.run_to_end().expect_err("the region empties").to_string();
    assert!(e.contains("measurement region is empty") && e.contains("measure.region_margin"), "{e}");
    for r in cell.records() {
        assert!(r.obs.values().iter().all(|v| v.is_finite()), "{:?}", r.obs);
    }
}

/// Sweep rerun: `procedure.growth_steps = 4294967296` ran for ever (within no cap) before the
/// shearing, whose length alone was bounded.
#[test]
fn the_steps_before_shearing_are_bounded_too() {
    for edit in [
        (|c: &mut PlaneShearConfig| c.procedure.growth_steps = 4_294_967_296) as fn(&mut PlaneShearConfig),
        |c| c.procedure.consolidation_steps = u64::MAX,
        |c| c.shear.increment_steps = 1 << 40,
    ] {
        let mut c = table_c();
        edit(&mut c);
        let e = refused(&c);
        assert!(e.contains("before the measured shearing") && e.contains("10000000000"), "{e}");
    }
}
