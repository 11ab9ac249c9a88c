//! Time per solve of the thesis's inclined-flow cases (Tables 6.4–6.6, N = H/d, h = N − 1) from
//! the automatic initial guess to max|E| < 1e-10, and of the Table 6.4 case refined to N = 400 at
//! h = 39 (tolerance 1e-9 there: the round-off floor of the energy rows at ΔZ = 1/399 is ≈ 1e-10;
//! see docs/incline.md). Run: `cargo bench -p granflow-incline --bench incline`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use granflow_incline::{Boundary, FlowModel, Geometry, InclineProblem, SolverOptions, solve};
use granflow_rheology::ModelKind;
use granflow_rheology::presets::preset;

// Table 6.4 prints the specularity 0.7854 (π/4 to four digits); the printed value is used.
#[allow(clippy::approx_constant)]
fn thesis_case(table: &str) -> InclineProblem {
    let (name, eps, phi, spec, theta, n, d, rho) = match table {
        "6.4" => ("table-6.4", 0.6, 24.5, 0.7854, 26.0, 40, 0.001, 2500.0),
        "6.5" => ("table-6.5", 0.65, 22.5, 0.2443, 23.0, 19, 0.004, 1095.0),
        "6.6" => ("table-6.6", 0.7, 22.5, 0.2443, 23.0, 27, 0.04, 1095.0),
        other => panic!("{other}"),
    };
    let model =
        FlowModel::try_from(preset(name).unwrap().build(ModelKind::StressCoefficient).unwrap()).unwrap();
    InclineProblem {
        model,
        geometry: Geometry {
            inclination: f64::to_radians(theta),
            depth_ratio: (n - 1) as f64,
            nodes: n,
            diameter: d,
            density: rho,
            gravity: 9.81,
        },
        boundary: Boundary {
            specularity: spec,
            wall_restitution: eps,
            wall_friction_angle: f64::to_radians(phi),
        },
    }
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("incline");
    group.sample_size(20);
    for table in ["6.4", "6.5", "6.6"] {
        let p = thesis_case(table);
        let opts = SolverOptions::default();
        assert!(solve(&p, &opts, None).unwrap().report.converged());
        group.bench_function(format!("table-{table}"), |b| {
            b.iter(|| solve(black_box(&p), &opts, None).unwrap())
        });
    }
    let mut p = thesis_case("6.4");
    p.geometry.nodes = 400;
    let opts = SolverOptions { tolerance: 1e-9, ..SolverOptions::default() };
    assert!(solve(&p, &opts, None).unwrap().report.converged());
    group.sample_size(10);
    group.bench_function("table-6.4-N400", |b| b.iter(|| solve(black_box(&p), &opts, None).unwrap()));
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
