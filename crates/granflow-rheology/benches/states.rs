//! State evaluations per second for every model (criterion), in f64 and, for the stress-coefficient
//! model, also with first derivatives (`Dual64`), plus the two inverses of shear tests.
//!
//! Each iteration evaluates one sweep of the framework grid: 71 void ratios from 0.60 to 1.30 × the
//! 7 shear velocities of the thesis's figures (497 states; states a model rejects, e.g. e ≤ e^m,
//! cost their validation and count as evaluations). Throughput is reported in states per second.
//! Run: `cargo bench -p granflow-rheology --bench states`; figures in `benches/README.md`.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use granflow_rheology::presets::preset;
use granflow_rheology::{ModelKind, Rheology};
use num_dual::Dual64;

const RHO: f64 = 1095.0;
const GD: [f64; 7] = [0.0247, 0.247, 0.443, 1.0, 2.5, 5.0, 10.0];

fn grid() -> Vec<(f64, f64)> {
    let mut g = Vec::new();
    for gd in GD {
        for k in 0..=70 {
            g.push((0.60 + 0.01 * k as f64, gd));
        }
    }
    g
}

fn model(p: &str, kind: ModelKind) -> Rheology {
    preset(p).and_then(|s| s.build(kind).ok()).unwrap_or_else(|| panic!("{p} {kind}"))
}

fn states(c: &mut Criterion) {
    let grid = grid();
    let mut group = c.benchmark_group("state");
    group.throughput(Throughput::Elements(grid.len() as u64));
    for (p, kind) in [
        ("table-6.1", ModelKind::Savage1982),
        ("table-6.2", ModelKind::Savage1998),
        ("table-6.1", ModelKind::Louge2003),
        ("table-6.3", ModelKind::StressCoefficient),
        ("jop-2006", ModelKind::MuI),
    ] {
        let m = model(p, kind);
        group.bench_function(format!("{kind}/f64"), |b| {
            b.iter(|| {
                let mut acc = 0.0;
                for &(e, gd) in &grid {
                    if let Ok(s) = m.state(black_box(e), black_box(gd), RHO) {
                        acc += s.sigma_z;
                    }
                }
                acc
            })
        });
    }
    let sc = model("table-6.3", ModelKind::StressCoefficient);
    group.bench_function("stress-coefficient/Dual64 (∂/∂e)", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for &(e, gd) in &grid {
                let e = Dual64::from_re(black_box(e)).derivative();
                if let Ok(s) = sc.state(e, Dual64::from(black_box(gd)), RHO) {
                    acc += s.sigma_z.eps;
                }
            }
            acc
        })
    });
    group.finish();
}

fn inverses(c: &mut Criterion) {
    let mut group = c.benchmark_group("inverse");
    group.sample_size(20);
    for (p, kind) in [("table-6.1", ModelKind::Savage1982), ("table-6.3", ModelKind::StressCoefficient)] {
        let m = model(p, kind);
        group.bench_function(format!("{kind}/void ratio at σz = 10 kPa, γ̇d = 1 m/s"), |b| {
            b.iter(|| {
                m.void_ratio_at_stress(black_box(1e4), 1.0, RHO).map(|s| s.void_ratio).unwrap_or(f64::NAN)
            })
        });
        group.bench_function(format!("{kind}/γ̇d at e = 0.8, σz = 20 kPa"), |b| {
            b.iter(|| {
                m.shear_velocity_at_stress(black_box(0.8), 2e4, RHO)
                    .map(|s| s.shear_velocity)
                    .unwrap_or(f64::NAN)
            })
        });
    }
    group.finish();
}

criterion_group!(benches, states, inverses);
criterion_main!(benches);
