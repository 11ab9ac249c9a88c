//! The clump benchmark packing (`problems::clump_packing`): its size, that it starts at rest and
//! jammed (most clumps touching), that it is reproducible from its seed, and that bad counts
//! are refused with the option's range.

use granflow_dem::problems::{self, CLUMP_PACKING_DIAMETER};

#[test]
fn packing_is_dense_at_rest_and_reproducible() {
    let n = 120;
    let mut sim = problems::clump_packing(n, 3).unwrap();
    assert_eq!(sim.bodies().len(), n);
    assert_eq!(sim.particles.len(), 3 * n);
    let b = sim.bodies();
    assert!(b.velocity.iter().chain(&b.angular_velocity).all(|v| *v == [0.0; 3]));
    // Clumps have the volume of a 5 mm sphere and sit above the floor.
    let v = std::f64::consts::PI / 6.0 * CLUMP_PACKING_DIAMETER.powi(3);
    assert!(b.volume.iter().all(|x| (x / v - 1.0).abs() < 1e-12));
    assert!((0..sim.particles.len()).all(|k| sim.particles.position[k][2] > 0.0));
    sim.setup().unwrap();
    let mut touching = vec![false; n];
    for c in sim.contacts() {
        for k in [c.index_a, c.index_b] {
            touching[sim.clump_of(k).unwrap()] = true;
        }
    }
    for c in sim.wall_contacts() {
        touching[sim.clump_of(c.index).unwrap()] = true;
    }
    let share = touching.iter().filter(|&&t| t).count() as f64 / n as f64;
    assert!(share > 0.5, "only {share} of the clumps touch another clump or the floor");
    // Both set up: the first list build re-sorts spheres and clumps alike.
    let mut again = problems::clump_packing(n, 3).unwrap();
    again.setup().unwrap();
    assert_eq!(again.bodies().position, sim.bodies().position);
}

#[test]
fn bad_counts_name_the_option() {
    for n in [0, problems::MAX_PACKING_CLUMPS + 1] {
        let e = problems::clump_packing(n, 1).expect_err("refused").to_string();
        assert!(e.contains("clumps") && e.contains("1 to"), "{e}");
    }
}
