//! Cylindrical walls (the inner and outer walls of a ring-shear cell, thesis Sec. 3.3): the
//! contact of a sphere with a cylinder is the plane contact at the tangent plane (curvature
//! neglected, R* = R, as PFC3D treats walls), and a spinning cylinder drags a frictional sphere
//! and records the reaction torque about its axis.

use granflow_dem::{
    CylinderSide, CylinderWall, Domain, Material, ParticleSpec, PlaneWall, SimConfig, Simulation, Wall,
};

fn sim_with(wall: Wall, x: f64, velocity: [f64; 3], gravity: [f64; 3]) -> Simulation {
    let domain = Domain { lo: [-1.0; 3], hi: [1.0; 3], periodic: [false; 3] };
    let mut cfg = SimConfig::new(domain, Material::thesis_table_3_1(), 0.04);
    cfg.gravity = gravity;
    let mut sim = Simulation::new(cfg).unwrap();
    sim.add_wall(wall).unwrap();
    let mut s = ParticleSpec::new([x, 0.0, 0.0], 0.02);
    s.velocity = velocity;
    sim.add_particle(s).unwrap();
    sim.set_time_step_from_safety_factor(0.2).unwrap();
    sim
}

/// Head-on impact on the outer wall of radius 0.5 m along x, and on the plane tangent to it
/// at x = 0.5 m: the same rebound (the two geometries differ only in the rounding of the
/// radial distance, so the velocities agree to 1e-9 relative).
#[test]
fn normal_impact_on_a_cylinder_equals_the_plane_tangent_to_it() {
    let cyl = CylinderWall::new([0.0; 3], [0.0, 0.0, 1.0], 0.5, CylinderSide::Inside, 0.0);
    let plane = PlaneWall::new([0.5, 0.0, 0.0], [-1.0, 0.0, 0.0], 0.0);
    let mut a = sim_with(cyl.into(), 0.45, [1.0, 0.0, 0.0], [0.0; 3]);
    let mut b = sim_with(plane.into(), 0.45, [1.0, 0.0, 0.0], [0.0; 3]);
    let steps = (0.1 / a.time_step()) as u64;
    let mut max_force: f64 = 0.0;
    for _ in 0..steps {
        a.step().unwrap();
        b.step().unwrap();
        max_force = max_force.max(a.wall_load(0).force[0]);
    }
    let (va, vb) = (a.particles.velocity[0], b.particles.velocity[0]);
    assert!(max_force > 0.0, "the sphere never touched the cylinder");
    assert!(va[0] < -0.5, "no rebound: {va:?}");
    assert!((va[0] / vb[0] - 1.0).abs() < 1e-9, "cylinder {va:?} vs plane {vb:?}");
    assert!(va[1].abs() < 1e-12 && va[2].abs() < 1e-12, "{va:?}");
}

/// A sphere pressed against the outer wall (gravity along +x) of a cylinder spinning at
/// ω = 2 rad/s about +z: friction drives it along +y (the surface moves at ω R ŷ there) and
/// the cylinder feels the reaction torque −R F_t about its axis; a frictionless cylinder does
/// neither.
#[test]
fn a_spinning_cylinder_drags_a_frictional_sphere_and_feels_the_torque() {
    for (friction, drags) in [(0.5, true), (0.0, false)] {
        let mut cyl = CylinderWall::new([0.0; 3], [0.0, 0.0, 1.0], 0.5, CylinderSide::Inside, friction);
        cyl.angular_velocity = 2.0;
        // Touching at the start (centre R − r from the axis), settled by gravity within 0.1 s.
        let mut sim = sim_with(cyl.into(), 0.48, [0.0; 3], [9.81, 0.0, 0.0]);
        let steps = (0.1 / sim.time_step()) as u64;
        sim.run(steps).unwrap();
        let v = sim.particles.velocity[0];
        let torque = sim.wall_load(0).torque[2];
        if drags {
            assert!(v[1] > 1e-3, "friction {friction}: no drag, v = {v:?}");
            assert!(torque < 0.0, "friction {friction}: torque {torque}");
        } else {
            assert!(v[1].abs() < 1e-12, "friction {friction}: v = {v:?}");
            assert!(torque.abs() < 1e-12, "friction {friction}: torque {torque}");
        }
    }
}
