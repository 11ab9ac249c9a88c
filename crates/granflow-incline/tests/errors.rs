//! Bad input is an error naming the field and its valid range, never a panic or NaN.

mod common;

use common::thesis_case;
use granflow_incline::{FlowModel, GuessProfile, InclineError, SolverOptions, solve};
use granflow_rheology::presets::preset;
use granflow_rheology::{ModelKind, Savage1998};

fn err_of(p: &granflow_incline::InclineProblem) -> String {
    solve(p, &SolverOptions::default(), None).unwrap_err().to_string()
}

#[test]
fn out_of_range_parameters_are_named() {
    let base = thesis_case("6.4");
    type Modify = Box<dyn Fn(&mut granflow_incline::InclineProblem)>;
    let cases: Vec<(Modify, &str, &str)> = vec![
        (Box::new(|p| p.geometry.inclination = 0.0), "geometry.angle_deg", "(0, 90) degrees"),
        (Box::new(|p| p.geometry.inclination = f64::NAN), "geometry.angle_deg", "(0, 90)"),
        (Box::new(|p| p.geometry.nodes = 4), "geometry.nodes", "[5, 1000]"),
        (Box::new(|p| p.geometry.nodes = 100_000), "geometry.nodes", "[5, 1000]"),
        (Box::new(|p| p.geometry.depth_ratio = -1.0), "geometry.depth_ratio", "(0, ∞)"),
        (Box::new(|p| p.geometry.diameter = 0.0), "geometry.diameter", "(0, ∞) m"),
        (Box::new(|p| p.geometry.density = -2500.0), "geometry.density", "kg/m³"),
        (Box::new(|p| p.geometry.gravity = f64::INFINITY), "geometry.gravity", "m/s²"),
        (Box::new(|p| p.boundary.specularity = 1.5), "boundary.specularity", "[0, 1]"),
        (Box::new(|p| p.boundary.wall_restitution = 0.0), "boundary.wall_restitution", "(0, 1]"),
        (
            Box::new(|p| p.boundary.wall_friction_angle = f64::to_radians(95.0)),
            "boundary.wall_friction_angle_deg",
            "[0, 90)",
        ),
    ];
    for (modify, name, range) in cases {
        let mut p = base;
        modify(&mut p);
        let msg = err_of(&p);
        assert!(msg.contains(name) && msg.contains(range), "{name}: {msg}");
    }
}

#[test]
fn elastic_particles_have_no_steady_temperature() {
    let mut set = preset("table-6.4").unwrap();
    set.restitution = Some(1.0);
    let mut p = thesis_case("6.4");
    p.model = FlowModel::try_from(set.build(ModelKind::StressCoefficient).unwrap()).unwrap();
    let msg = err_of(&p);
    assert!(msg.contains("restitution") && msg.contains("(0, 1)"), "{msg}");
}

#[test]
fn savage_1998_is_refused_with_a_reason() {
    let m = granflow_rheology::Rheology::Savage1998(Savage1998 {
        max_solid_fraction: 0.65,
        ad_product: 0.18,
        gamma: 0.85,
        lambda: 0.027,
    });
    match FlowModel::try_from(m) {
        Err(InclineError::UnsupportedModel { model, reason }) => {
            assert_eq!(model, "savage1998");
            assert!(reason.contains("restitution"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn bad_solver_options_are_named() {
    let p = thesis_case("6.5");
    for (opts, name) in [
        (SolverOptions { tolerance: 0.0, ..SolverOptions::default() }, "solver.tolerance"),
        // 1e308 once reported "converged in 0 iterations" with R1 = 73.
        (SolverOptions { tolerance: 1e308, ..SolverOptions::default() }, "solver.tolerance"),
        (SolverOptions { max_iterations: 1_000_000, ..SolverOptions::default() }, "solver.max_iterations"),
        (SolverOptions { max_iterations: 0, ..SolverOptions::default() }, "solver.max_iterations"),
        (SolverOptions { min_step: 1.0, ..SolverOptions::default() }, "solver.min_step"),
    ] {
        let msg = solve(&p, &opts, None).unwrap_err().to_string();
        assert!(msg.contains(name), "{msg}");
    }
}

#[test]
fn malformed_guesses_are_rejected() {
    let p = thesis_case("6.5");
    let good = GuessProfile {
        z: vec![0.0, 0.5, 1.0],
        solid_fraction: vec![0.55; 3],
        velocity: vec![0.2, 1.0, 1.7],
        temperature: vec![0.05, 0.02, 0.005],
    };
    let cases = [
        (GuessProfile { z: vec![0.0, 0.5, 0.9], ..good.clone() }, "cover [0, 1]"),
        (GuessProfile { z: vec![0.0, 0.6, 0.5], ..good.clone() }, "increase"),
        (GuessProfile { temperature: vec![0.05, -0.02, 0.005], ..good.clone() }, "T_hat"),
        (GuessProfile { velocity: vec![0.2, f64::NAN, 1.7], ..good.clone() }, "u_hat"),
        (GuessProfile { solid_fraction: vec![0.55; 2], ..good.clone() }, "same length"),
    ];
    for (g, word) in cases {
        let msg = solve(&p, &SolverOptions::default(), Some(&g)).unwrap_err().to_string();
        assert!(msg.contains("initial guess") && msg.contains(word), "{word}: {msg}");
    }
}
