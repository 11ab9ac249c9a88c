//! Time per solve of the thesis's inclined-flow cases (Tables 6.4–6.6, N = H/d, h = N − 1) from
//! the automatic initial guess to max|E| < 1e-10, and of the Table 6.4 case refined to N = 400 at
//! h = 39 (tolerance 1e-9 there: the round-off floor of the energy rows at ΔZ = 1/399 is ≈ 1e-10;
//! see docs/incline.md). Run: `cargo bench -p granflow-incline --bench incline`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use granflow_incline::{InclineProblem, SolverOptions, solve};

fn thesis_case(table: &str) -> InclineProblem {
    granflow_incline::thesis_case(&format!("table-{table}")).expect("thesis case")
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
