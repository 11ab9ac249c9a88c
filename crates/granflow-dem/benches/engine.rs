//! Criterion benchmarks of the engine (see benches/README.md for what each measures).

use criterion::{Criterion, criterion_group, criterion_main};
use granflow_dem::problems;

fn shear_cell_steps(c: &mut Criterion) {
    let mut sim = problems::shear_cell(0.04, 1.0, 1).expect("set-up");
    sim.run(200).expect("warm-up");
    c.bench_function("shear_cell_912_step", |b| b.iter(|| sim.step().expect("step")));
}

fn lattice(c: &mut Criterion) {
    use granflow_dem::{Domain, Material, ParticleSpec, SimConfig, Simulation};
    // A compressed simple-cubic lattice of 16³ spheres: every sphere has six contacts.
    let n = 16;
    let d = 0.04;
    let a = 0.995 * d;
    let l = n as f64 * a;
    let domain = Domain { lo: [0.0; 3], hi: [l; 3], periodic: [true; 3] };
    let mut sim = Simulation::new(SimConfig::new(domain, Material::thesis_table_3_1(), d)).expect("cfg");
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                sim.add_particle(ParticleSpec::new(
                    [(i as f64 + 0.5) * a, (j as f64 + 0.5) * a, (k as f64 + 0.5) * a],
                    0.5 * d,
                ))
                .expect("add");
            }
        }
    }
    sim.set_time_step_from_safety_factor(0.25).expect("dt");
    sim.run(10).expect("warm-up");
    c.bench_function("lattice_4096_hertz_step", |b| b.iter(|| sim.step().expect("step")));
}

criterion_group!(benches, shear_cell_steps, lattice);
criterion_main!(benches);
