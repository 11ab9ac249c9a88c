//! The shared set-ups build what they promise.

use granflow_dem::problems;

/// The plane-shear-like box: 912 spheres, App. A.1 sizes (mean d), dense after growth, and the
/// bottom layer's recorded load is the reaction of the flowing spheres on it.
#[test]
fn shear_cell_box_is_dense_and_records_layer_loads() {
    let d = 0.04;
    let mut sim = problems::shear_cell(d, 1.0, 7).unwrap();
    assert_eq!(sim.particles.len(), 912);
    let free: Vec<usize> = (0..912).filter(|&k| sim.is_free(k)).collect();
    assert_eq!(free.len(), 750);
    let mean_d: f64 = free.iter().map(|&k| 2.0 * sim.particles.radius[k]).sum::<f64>() / 750.0;
    assert!((mean_d / d - 1.0).abs() < 1e-12, "{mean_d}");
    let vol: f64 =
        free.iter().map(|&k| 4.0 / 3.0 * std::f64::consts::PI * sim.particles.radius[k].powi(3)).sum();
    let phi = vol / (9.0 * d * 9.0 * d * 8.0 * d);
    println!("solid fraction between the layers: {phi:.3}");
    assert!(phi > 0.5, "dense box expected, φ = {phi}");
    sim.run(200).unwrap();
    let th = sim.thermo();
    assert!(th.contacts > 750, "contacts {}", th.contacts);
    // Newton's third law across the system: the loads on both layers balance the net contact
    // force on all free spheres.
    let mut f_free = [0.0; 3];
    for &k in &free {
        for (acc, f) in f_free.iter_mut().zip(sim.particles.force[k]) {
            *acc += f;
        }
    }
    let fb = sim.group_load(1).force;
    let ft = sim.group_load(2).force;
    for a in 0..3 {
        let s = f_free[a] + fb[a] + ft[a];
        assert!(s.abs() < 1e-9 * (1.0 + fb[a].abs() + ft[a].abs()), "axis {a}: {s}");
    }
}

/// The contact views report the tangent normal stiffness dFn/dδ = (3/2) Fn/δ of a Hertz
/// contact (elastic, at rest), for sphere pairs and sphere–wall contacts alike.
#[test]
fn contact_views_report_the_hertz_tangent_stiffness() {
    use granflow_dem::{
        ContactModel, Domain, HertzDamping, Material, Mixing, ParticleSpec, PlaneWall, SimConfig, Simulation,
    };
    let domain = Domain { lo: [-1.0; 3], hi: [1.0; 3], periodic: [false; 3] };
    let mut cfg = SimConfig::new(domain, Material::thesis_table_3_1(), 0.04);
    cfg.contact = ContactModel::HertzMindlin { damping: HertzDamping::None, mixing: Mixing::Pfc };
    let mut sim = Simulation::new(cfg).unwrap();
    sim.add_wall(PlaneWall::new([0.0, -0.0199, 0.0], [0.0, 1.0, 0.0], 0.5)).unwrap();
    sim.add_particle(ParticleSpec::new([0.0, 0.0, 0.0], 0.02)).unwrap();
    sim.add_particle(ParticleSpec::new([0.0399, 0.0, 0.0], 0.02)).unwrap();
    sim.set_time_step(1e-7).unwrap();
    sim.setup().unwrap();
    let c: Vec<_> = sim.contacts().collect();
    let w: Vec<_> = sim.wall_contacts().collect();
    assert_eq!((c.len(), w.len()), (1, 2));
    let pair = [c[0].normal_stiffness, c[0].normal_force, c[0].overlap];
    let walls = w.iter().map(|w| [w.normal_stiffness, w.normal_force, w.overlap]);
    for [k, f, d] in std::iter::once(pair).chain(walls) {
        assert!((k / (1.5 * f / d) - 1.0).abs() < 1e-9, "{k} vs {}", 1.5 * f / d);
    }
}
