//! Unit tests of the simulation: bit-identity of the packed kernels, thread independence.

use super::*;
use crate::vec3::{norm2, sub};
use crate::wall::PlaneWall;

use crate::contact::HookeParams;
use rand::{RngExt, SeedableRng};

/// A jittered, compressed lattice of 6912 spheres (four force-pass chunks) with two sizes,
/// random velocities and spins, gravity and a floor wall: many contacts across chunk
/// borders and with the wall.
fn packed_box(law: ContactModel) -> Simulation {
    let (nx, ny, nz) = (24, 24, 12);
    let d = 0.04;
    let a = 0.97 * d;
    let domain = Domain {
        lo: [0.0; 3],
        hi: [nx as f64 * a, ny as f64 * a, 2.0 * nz as f64 * a],
        periodic: [true, true, false],
    };
    let mut material = Material::thesis_table_3_1();
    material.youngs_modulus = 5e6;
    let mut cfg = SimConfig::new(domain, material, d);
    cfg.contact = law;
    cfg.gravity = [1.0, 0.0, -9.81];
    let mut sim = Simulation::new(cfg).unwrap();
    sim.add_wall(PlaneWall::new([0.0; 3], [0.0, 0.0, 1.0], 0.4)).unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
    for i in 0..nx {
        for j in 0..ny {
            for k in 0..nz {
                let x = [i, j, k].map(|c| (c as f64 + 0.5) * a + 0.002 * (rng.random::<f64>() - 0.5));
                let r = if (i + j + k) % 3 == 0 { 0.45 * d } else { 0.5 * d };
                let mut s = ParticleSpec::new(x, r);
                s.velocity = [0, 1, 2].map(|_| 0.5 * (rng.random::<f64>() - 0.5));
                s.spin = [0, 1, 2].map(|_| 20.0 * (rng.random::<f64>() - 0.5));
                sim.add_particle(s).unwrap();
            }
        }
    }
    sim.set_time_step_from_safety_factor(0.25).unwrap();
    sim
}

fn bits(sim: &Simulation) -> Vec<u64> {
    let mut v = sim.particles.state_bits();
    v.extend(sim.wall_load(0).force.iter().chain(&sim.wall_load(0).torque).map(|x| x.to_bits()));
    v
}

/// The chunked force pass sums every force in an order fixed by the chunks, never by the
/// threads: 1, 2 and 3 threads give the same bits, with contacts across chunk borders.
#[test]
fn chunked_force_pass_is_bit_identical_for_any_thread_count() {
    let hooke = ContactModel::Hooke(HookeParams {
        kn: 2e4,
        kt: None,
        gamma_n: 50.0,
        gamma_t: None,
        friction: 0.5,
        tangential_damping: true,
        limit_damping: false,
    });
    for law in [ContactModel::default(), hooke] {
        let run = |threads: usize| -> (Vec<u64>, usize, u64) {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                let mut sim = packed_box(law);
                assert!(sim.particles.len() > 3 * CHUNK);
                let mut cross = 0;
                for _ in 0..150 {
                    sim.step().unwrap();
                    cross += sim.outbox.iter().map(|o| o.cross.len()).sum::<usize>();
                }
                (bits(&sim), cross, sim.rebuild_count())
            })
        };
        let (one, cross, rebuilds) = run(1);
        assert!(cross > 1000, "contacts across chunk borders must occur ({cross})");
        assert!(rebuilds > 1, "the window must include a neighbour rebuild");
        assert!(one == run(2).0, "2 threads differ from 1");
        assert!(one == run(3).0, "3 threads differ from 1");
    }
}

/// A polydisperse periodic gas drifting as a whole (1.5 m/s along x) with random
/// velocities on top; optionally a resting prescribed group (like the chute's frozen base).
fn drifting_gas(with_fixed: bool) -> Simulation {
    use crate::insertion::{SizeClass, random_packing};
    let domain = Domain { lo: [0.0; 3], hi: [0.3, 0.25, 0.25], periodic: [true; 3] };
    let classes = [SizeClass { diameter: 0.02, count: 300 }, SizeClass { diameter: 0.035, count: 80 }];
    let placed = random_packing(&domain, [0.0; 3], domain.hi, &classes, 0.0, 5, 1_000_000).unwrap();
    let mut material = Material::thesis_table_3_1();
    material.youngs_modulus = 1e7;
    let mut sim = Simulation::new(SimConfig::new(domain, material, 0.025)).unwrap();
    let fixed = sim.add_group("fixed", crate::group::Motion::Prescribed, [0.0; 3]);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(8);
    for (k, q) in placed.iter().enumerate() {
        let mut s = ParticleSpec::new(q.position, q.radius);
        if with_fixed && k % 8 == 0 {
            s.group = fixed;
        } else {
            s.velocity =
                [0, 1, 2].map(|c| if c == 0 { 1.5 } else { 0.0 } + 0.4 * (rng.random::<f64>() - 0.5));
        }
        sim.add_particle(s).unwrap();
    }
    sim.set_time_step_from_safety_factor(0.25).unwrap();
    sim
}

/// Every touching pair, by brute force over the minimum image: (lower id, higher id).
fn touching(sim: &Simulation) -> Vec<(u32, u32)> {
    let p = &sim.particles;
    let mut v = Vec::new();
    for a in 0..p.len() {
        for b in a + 1..p.len() {
            if !sim.is_free(a) && !sim.is_free(b) {
                continue;
            }
            let d = sim.config().domain.minimum_image(sub(p.position[b], p.position[a]));
            if norm2(d) < (p.radius[a] + p.radius[b]).powi(2) {
                v.push((p.id[a].min(p.id[b]), p.id[a].max(p.id[b])));
            }
        }
    }
    v.sort();
    v
}

/// The rebuild rule (two largest displacements, or the box bounding all displacements,
/// within the skin) never lets a touching pair be missing from the list, and the box bound
/// keeps a drifting packing's list longer than the half-skin rule would.
#[test]
fn rebuild_rule_never_misses_a_contact() {
    for with_fixed in [false, true] {
        let mut sim = drifting_gas(with_fixed);
        let mut checked = 0;
        for _ in 0..1500 {
            sim.step().unwrap();
            let mut listed: Vec<(u32, u32)> =
                sim.contacts().map(|c| (c.id_a.min(c.id_b), c.id_a.max(c.id_b))).collect();
            listed.sort();
            let want = touching(&sim);
            checked += want.len();
            assert_eq!(listed, want, "step {}", sim.step_count());
        }
        assert!(checked > 5000, "the run must have many contacts ({checked})");
        // 1500 steps of drift at ≥ 1.5 m/s move every sphere by many skins.
        let travel = 1.5 * 1500.0 * sim.time_step();
        let half_skin_rebuilds = travel / (0.5 * sim.config().skin);
        if !with_fixed {
            assert!(
                (sim.rebuild_count() as f64) < 0.5 * half_skin_rebuilds,
                "{} rebuilds",
                sim.rebuild_count()
            );
        }
    }
}
