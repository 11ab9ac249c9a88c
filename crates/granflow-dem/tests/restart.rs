//! Restart and determinism: a checkpointed and restored run continues bit for bit like the
//! uninterrupted one (contact history, neighbour list, sort order, prescribed groups, moving
//! walls, random stream included); the same set-up gives the same numbers for 1 and 2 threads.

use granflow_dem::insertion::{SizeClass, random_packing};
use granflow_dem::{
    Domain, FORCE_CHUNK, Material, Motion, ParticleSpec, PlaneWall, SimConfig, Simulation, checkpoint,
};
use rand::RngExt;

fn build(seed: u64) -> Simulation {
    build_tiled(seed, 1)
}

/// The set-up of `build`, `tiles` × `tiles` times as wide in x and y (same heights and packing
/// density): 280 tiles² spheres.
fn build_tiled(seed: u64, tiles: usize) -> Simulation {
    let t = tiles as f64;
    let (lx, ly, lz) = (0.25 * t, 0.25 * t, 0.3);
    let domain = Domain { lo: [0.0; 3], hi: [lx, ly, lz], periodic: [true, true, false] };
    let n2 = tiles * tiles;
    let classes =
        [SizeClass { diameter: 0.02, count: 120 * n2 }, SizeClass { diameter: 0.03, count: 60 * n2 }];
    let placed =
        random_packing(&domain, [0.0, 0.0, 0.026], [lx, ly, 0.13], &classes, 0.0, seed, 100_000).unwrap();
    // A soft material keeps the contact time long enough for many collisions in a short test.
    let mut material = Material::thesis_table_3_1();
    material.youngs_modulus = 5e6;
    let mut cfg = SimConfig::new(domain, material, 0.025);
    cfg.gravity = [0.5, 0.0, -9.81];
    cfg.sort_interval = 2;
    let mut sim = Simulation::new(cfg).unwrap();
    // A rough base layer moving in x (prescribed group) and a lid wall moving down.
    let base = sim.add_group("base", Motion::Prescribed, [lx / 2.0, ly / 2.0, 0.01]);
    for i in 0..10 * tiles {
        for j in 0..10 * tiles {
            let mut s =
                ParticleSpec::new([(i as f64 + 0.5) * 0.025, (j as f64 + 0.5) * 0.025, 0.0125], 0.0125);
            s.group = base;
            sim.add_particle(s).unwrap();
        }
    }
    sim.set_group_velocity(base, [0.3, 0.0, 0.0], [0.0; 3]).unwrap();
    let lid = sim.add_wall(PlaneWall::new([0.0, 0.0, 0.29], [0.0, 0.0, -1.0], 0.3)).unwrap();
    sim.set_wall_velocity(lid, [0.0, 0.0, -0.05]);
    let mut rng = <rand_xoshiro::Xoshiro256PlusPlus as rand::SeedableRng>::seed_from_u64(seed);
    for p in placed {
        let mut s = ParticleSpec::new(p.position, p.radius);
        s.velocity = [0, 1, 2].map(|_| 4.0 * (rng.random::<f64>() - 0.5));
        sim.add_particle(s).unwrap();
    }
    sim.set_time_step_from_safety_factor(0.25).unwrap();
    sim
}

fn fingerprint(sim: &Simulation) -> Vec<u64> {
    let mut v = sim.particles.state_bits();
    for g in sim.groups() {
        v.extend(g.force.iter().chain(&g.torque).map(|x| x.to_bits()));
    }
    v.extend(sim.wall_load(0).force.iter().map(|x| x.to_bits()));
    v.push(sim.time().to_bits());
    v
}

#[test]
fn restored_run_continues_bit_identically() {
    let mut a = build(9);
    a.run(1500).unwrap();
    let bytes = checkpoint::to_bytes(&a, b"controller-state").unwrap();
    let mut contacts = 0;
    for _ in 0..1500 {
        a.step().unwrap();
        contacts += a.thermo().contacts + a.thermo().wall_contacts;
    }
    let (mut b, user) = checkpoint::from_bytes(&bytes).unwrap();
    assert_eq!(user, b"controller-state");
    // Random stream continues too.
    let ra: f64 = a.rng.clone().random();
    b.run(1500).unwrap();
    let rb: f64 = b.rng.clone().random();
    assert_eq!(ra.to_bits(), rb.to_bits());
    assert!(a.rebuild_count() > 10, "the window must include neighbour rebuilds and re-sorts");
    assert!(contacts > 1000, "the window must include many contacts ({contacts})");
    assert_eq!(fingerprint(&a), fingerprint(&b));
    assert_eq!(a.step_count(), b.step_count());
}

#[test]
fn truncated_checkpoint_is_an_error() {
    let a = build(3);
    let bytes = checkpoint::to_bytes(&a, &[]).unwrap();
    let err = checkpoint::from_bytes(&bytes[..bytes.len() - 3]).expect_err("must fail");
    assert!(err.to_string().contains("truncated"), "{err}");
}

/// One flipped byte anywhere in the payload is refused before anything is decoded (without the
/// checksum a flipped bit in a position or a velocity resumes into different physics).
#[test]
fn damaged_checkpoint_is_refused_by_its_checksum() {
    let a = build(3);
    let bytes = checkpoint::to_bytes(&a, b"controller state").unwrap();
    for at in [24, 25, bytes.len() / 3, bytes.len() / 2, bytes.len() - 1] {
        let mut bad = bytes.clone();
        bad[at] ^= 0x10;
        let err = checkpoint::from_bytes(&bad).expect_err("must fail").to_string();
        assert!(err.contains("checksum mismatch"), "byte {at}: {err}");
    }
    let mut longer = bytes.clone();
    longer.extend_from_slice(b"xyz");
    let err = checkpoint::from_bytes(&longer).expect_err("must fail").to_string();
    assert!(err.contains("3 trailing bytes"), "{err}");
    let err = checkpoint::from_bytes(&bytes[..10]).expect_err("must fail").to_string();
    assert!(err.contains("truncated") && err.contains("header"), "{err}");
    let err = checkpoint::from_bytes(b"GFDEMCK").expect_err("must fail").to_string();
    assert!(err.contains("bad magic"), "{err}");
    assert!(checkpoint::from_bytes(&bytes).is_ok());
}

/// The thread count must not change a bit, with the force pass split into several chunks (each
/// summed on its own, the contributions across chunk borders added afterwards in chunk order) so
/// that 2 threads really run chunks side by side and the cross-chunk sums are exercised.
#[test]
fn same_seed_same_numbers_for_one_and_two_threads() {
    let run = |threads: usize, seed: u64| -> (Vec<u64>, usize, usize) {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            // 16 tiles of the small set-up: 4480 spheres, three chunks.
            let mut s = build_tiled(seed, 4);
            let mut across = 0;
            for _ in 0..800 {
                s.step().unwrap();
                // Chunk c holds the spheres c·FORCE_CHUNK .. in the force pass's order, the order
                // of the indices that `contacts` reports.
                across += s.contacts().filter(|c| c.index_a / FORCE_CHUNK != c.index_b / FORCE_CHUNK).count();
            }
            (fingerprint(&s), s.particles.len(), across)
        })
    };
    let (one, n, across) = run(1, 4);
    let chunks = n.div_ceil(FORCE_CHUNK);
    println!("{n} spheres, {chunks} force chunks, {across} contact-steps across chunk borders");
    assert!(chunks >= 3, "{n} spheres make {chunks} force chunks of {FORCE_CHUNK}; the test needs several");
    assert!(across > 1000, "contacts across chunk borders must occur ({across} contact-steps)");
    assert_eq!(one, run(1, 4).0, "same seed, same thread count");
    assert_eq!(one, run(2, 4).0, "thread count must not change the results");
    assert_ne!(one, run(1, 5).0, "a different seed gives a different packing");
}

/// Contact history must follow the spheres through re-sorting of the columns: the same run with
/// a re-sort at every neighbour rebuild and without any re-sort agrees to round-off (sums over
/// a sphere's contacts change order, nothing else).
#[test]
fn history_survives_resorting() {
    let run = |sort_interval: u32, steps: u64| -> Vec<f64> {
        let mut sim = build(21);
        let cfg = sim.config().clone();
        let mut cfg2 = cfg.clone();
        cfg2.sort_interval = sort_interval;
        // Rebuild the same set-up with the chosen sort interval.
        let mut s2 = Simulation::new(cfg2).unwrap();
        let base = s2.add_group("base", Motion::Prescribed, [0.125, 0.125, 0.01]);
        for k in 0..sim.particles.len() {
            let g = sim.particles.group[k];
            let mut p = ParticleSpec::new(sim.particles.position[k], sim.particles.radius[k]);
            p.id = Some(sim.particles.id[k]);
            p.velocity = sim.particles.velocity[k];
            p.group = if g == 0 { 0 } else { base };
            s2.add_particle(p).unwrap();
        }
        s2.set_group_velocity(base, [0.3, 0.0, 0.0], [0.0; 3]).unwrap();
        s2.set_time_step(sim.time_step()).unwrap();
        sim = s2;
        sim.run(steps).unwrap();
        assert!(sim.rebuild_count() > 3, "rebuilds {}", sim.rebuild_count());
        let mut v: Vec<(u32, f64)> =
            (0..sim.particles.len()).map(|k| (sim.particles.id[k], sim.particles.velocity[k][0])).collect();
        v.sort_by_key(|e| e.0);
        v.into_iter().map(|e| e.1).collect()
    };
    // Round-off differences grow exponentially in a granular packing (measured: 10⁻¹⁷ m/s
    // after 200 steps, 10⁻¹⁴ after 400, 10⁻¹¹ after 800, 10⁻⁵ after 1600); a history lost or
    // mismatched at a re-sort gives differences of order 10⁻¹ at once.
    let sorted = run(1, 800);
    let unsorted = run(0, 800);
    let worst = sorted.iter().zip(&unsorted).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    println!("800 steps: largest velocity difference: {worst:e} m/s");
    assert!(worst < 1e-9, "re-sorting changed the dynamics: {worst}");
}
