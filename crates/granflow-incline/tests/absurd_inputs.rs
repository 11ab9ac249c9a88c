//! Finite but absurd inputs (the "absurd config" sweep): each is refused up front, before the
//! solver runs, by an error that names the key and its valid range.

mod common;

use common::thesis_case;
use granflow_incline::config::{BoundaryConfig, GeometryConfig, RheologyConfig, SolverConfig};
use granflow_incline::{InclineConfig, InclineProblem};
use granflow_rheology::ModelKind;
use granflow_rheology::patch::{Beta1Patch, ParameterPatch};

fn refused(p: &InclineProblem) -> String {
    p.validate().expect_err("an absurd value must be refused").to_string()
}

/// Table 6.4 much as the config `examples/incline/table-6.4.toml` (specularity 0.7), with `params`.
fn table_6_4(params: ParameterPatch) -> InclineConfig {
    InclineConfig {
        rheology: RheologyConfig {
            model: ModelKind::StressCoefficient,
            preset: "table-6.4".into(),
            params,
            overrides: None,
        },
        geometry: GeometryConfig {
            angle_deg: 26.0,
            depth_ratio: 39.0,
            nodes: 40,
            diameter: 0.001,
            density: 2500.0,
            gravity: 9.81,
        },
        boundary: Some(BoundaryConfig {
            specularity: 0.7,
            wall_restitution: 0.6,
            wall_friction_angle_deg: 24.5,
        }),
        solver: SolverConfig::default(),
    }
}

#[test]
fn the_shipped_table_6_4_config_is_accepted() {
    table_6_4(ParameterPatch::default()).problem().expect("table 6.4");
}

#[test]
fn absurd_diameters_are_refused_naming_geometry_diameter() {
    for d in [1e308, 1e-300, 2.0, 1e-8] {
        let mut p = thesis_case("6.4");
        p.geometry.diameter = d;
        let e = refused(&p);
        assert!(e.contains("geometry.diameter") && e.contains("[0.0000001, 1] m"), "{d}: {e}");
    }
}

#[test]
fn absurd_densities_are_refused_naming_geometry_density() {
    for rho in [1e308, 1e-300, 0.5, 2e5] {
        let mut p = thesis_case("6.5");
        p.geometry.density = rho;
        let e = refused(&p);
        assert!(e.contains("geometry.density") && e.contains("[1, 100000] kg/m³"), "{rho}: {e}");
    }
}

#[test]
fn absurd_gravities_are_refused_naming_geometry_gravity() {
    for g in [1e308, 1e-300, 1e-4, 2e3] {
        let mut p = thesis_case("6.6");
        p.geometry.gravity = g;
        let e = refused(&p);
        assert!(e.contains("geometry.gravity") && e.contains("[0.001, 1000] m/s²"), "{g}: {e}");
    }
}

#[test]
fn the_config_refuses_an_absurd_gravity_before_solving() {
    let mut c = table_6_4(ParameterPatch::default());
    c.geometry.gravity = 1e308;
    let e = c.problem().expect_err("refused").to_string();
    assert!(e.contains("geometry.gravity"), "{e}");
}

#[test]
fn a_huge_beta1_m5_is_refused_naming_the_key() {
    let patch = ParameterPatch {
        beta1: Some(Beta1Patch { m5: Some(1e308), ..Default::default() }),
        ..Default::default()
    };
    let e = table_6_4(patch).problem().expect_err("refused").to_string();
    assert!(e.contains("beta1.m5") && e.contains("(0, 10]"), "{e}");
    // The thesis's value and the bound itself are accepted.
    for m5 in [0.035, 10.0] {
        let patch = ParameterPatch {
            beta1: Some(Beta1Patch { m5: Some(m5), ..Default::default() }),
            ..Default::default()
        };
        table_6_4(patch).problem().expect("accepted");
    }
}
