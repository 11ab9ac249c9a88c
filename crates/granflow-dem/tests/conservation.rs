//! Conservation checks on a dense periodic polydisperse gas (no gravity, no walls):
//! linear momentum to round-off with friction and damping; total energy (kinetic + Hertz
//! elastic energy (8/15)E*√R* δ^{5/2}, Johnson 1985) for elastic frictionless contacts to the
//! integrator's second-order accuracy.

use granflow_dem::insertion::{SizeClass, random_packing};
use granflow_dem::{
    ContactModel, Domain, HertzDamping, Material, Mixing, ParticleSpec, SimConfig, Simulation,
};
use rand::{RngExt, SeedableRng};

fn gas(material: Material, damping: HertzDamping, seed: u64) -> Simulation {
    let l = 0.22;
    let domain = Domain { lo: [0.0; 3], hi: [l; 3], periodic: [true; 3] };
    let classes = [
        SizeClass { diameter: 0.02, count: 150 },
        SizeClass { diameter: 0.04, count: 40 },
        SizeClass { diameter: 0.06, count: 10 },
    ];
    let placed = random_packing(&domain, domain.lo, domain.hi, &classes, 0.0, seed, 100_000).unwrap();
    let mut cfg = SimConfig::new(domain, material, 0.04);
    cfg.contact = ContactModel::HertzMindlin { damping, mixing: Mixing::Pfc };
    cfg.sort_interval = 3;
    let mut sim = Simulation::new(cfg).unwrap();
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed + 1);
    for p in placed {
        let mut s = ParticleSpec::new(p.position, p.radius);
        s.velocity = [0, 1, 2].map(|_| 10.0 * (rng.random::<f64>() - 0.5));
        s.spin = [0, 1, 2].map(|_| 50.0 * (rng.random::<f64>() - 0.5));
        sim.add_particle(s).unwrap();
    }
    sim
}

#[test]
fn linear_momentum_is_conserved_to_round_off() {
    let mut m = Material::thesis_table_3_1();
    m.restitution = 0.5;
    let mut sim = gas(m, HertzDamping::Pfc, 11);
    sim.set_time_step_from_safety_factor(0.25).unwrap();
    let p0 = sim.momentum();
    let scale: f64 = (0..sim.particles.len())
        .map(|k| sim.particles.mass[k] * granflow_dem::vec3::norm(sim.particles.velocity[k]))
        .sum();
    let mut contacts = 0;
    for _ in 0..4000 {
        sim.step().unwrap();
        contacts += sim.thermo().contacts;
    }
    let p1 = sim.momentum();
    assert!(contacts > 100, "the gas must collide ({contacts} contacts seen)");
    assert!(sim.rebuild_count() > 3);
    for k in 0..3 {
        assert!((p1[k] - p0[k]).abs() < 1e-12 * scale, "axis {k}: {} vs {}", p1[k], p0[k]);
    }
}

fn total_energy(sim: &Simulation, m: &Material) -> f64 {
    let (e_star, _) = granflow_dem::material::effective_moduli(m, Some(m), Mixing::Pfc);
    let th = sim.thermo();
    let mut u = 0.0;
    for c in sim.contacts() {
        let (ra, rb) = (sim.particles.radius[c.index_a], sim.particles.radius[c.index_b]);
        let rs = ra * rb / (ra + rb);
        u += 8.0 / 15.0 * e_star * rs.sqrt() * c.overlap.powf(2.5);
    }
    th.kinetic_energy + th.rotational_energy + u
}

fn max_energy_error(dt_factor: f64) -> f64 {
    let mut m = Material::thesis_table_3_1();
    m.friction = 0.0;
    m.restitution = 1.0;
    let mut sim = gas(m, HertzDamping::None, 5);
    let dt = sim.set_time_step_from_safety_factor(0.25).unwrap() * dt_factor;
    sim.set_time_step(dt).unwrap();
    let t_end = 4000.0 * dt / dt_factor;
    sim.setup().unwrap();
    let e0 = total_energy(&sim, &m);
    let mut worst = 0.0f64;
    while sim.time() < t_end {
        sim.step().unwrap();
        worst = worst.max((total_energy(&sim, &m) - e0).abs() / e0);
    }
    worst
}

#[test]
fn energy_of_elastic_frictionless_gas_is_conserved_to_second_order() {
    let e1 = max_energy_error(1.0);
    let e2 = max_energy_error(0.5);
    println!("max relative energy error: Δt {e1:.3e}, Δt/2 {e2:.3e}, ratio {:.2}", e1 / e2);
    // Velocity Verlet: bounded error ∝ Δt² (ratio 4 when halving Δt). The largest error of a run
    // is one contact event, a different one at each Δt once the trajectories diverge, so single
    // ratios scatter (measured 7.7, 4.0, 3.2, 6.3 for Δt … Δt/16; order 2.3 overall); ≥ 3 allows
    // for that and for the non-smooth contact onset. The absolute bound is only a sanity check: at App. A.1's
    // Δt = 0.25 × the Rayleigh step and impacts of up to ~10 m/s a contact spans a few tens of
    // steps, which gives errors of order 10⁻³.
    assert!(e1 < 1e-2, "energy error {e1}");
    assert!(e1 / e2 > 3.0, "not second order: {e1} vs {e2}");
}
