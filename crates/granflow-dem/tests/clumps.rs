//! Rigid clumps against analytic results: the torque-free symmetric top (precession rate), the
//! intermediate-axis (Dzhanibekov) flip of an asymmetric body against the elliptic-function
//! solution of Euler's equations, the order of the energy error in the time step and exact
//! momentum conservation in a frictionless gas of clumps, impacts on a wall against hand
//! calculations, and restart and thread-count bit-identity with clumps.

use std::f64::consts::PI;

use granflow_dem::clump::{ClumpShape, ClumpTemplate, MemberSphere};
use granflow_dem::insertion::{SizeClass, random_packing};
use granflow_dem::quat::{self, Quat};
use granflow_dem::vec3::{Vec3, cross, dot, norm, scale, sub};
use granflow_dem::{
    ClumpSpec, ContactModel, Domain, HookeParams, Material, ParticleSpec, PlaneWall, SimConfig, Simulation,
    checkpoint,
};
use rand::{RngExt, SeedableRng};

fn hooke(kn: f64, gamma_n: f64, friction: f64) -> ContactModel {
    ContactModel::Hooke(HookeParams {
        kn,
        kt: None,
        gamma_n,
        gamma_t: Some(0.0),
        friction,
        tangential_damping: false,
        limit_damping: false,
    })
}

fn open_sim(contact: ContactModel, gravity: Vec3) -> Simulation {
    let domain = Domain { lo: [-1.0; 3], hi: [1.0; 3], periodic: [false; 3] };
    let mut cfg = SimConfig::new(domain, Material::thesis_table_3_1(), 0.02);
    cfg.contact = contact;
    cfg.gravity = gravity;
    Simulation::new(cfg).unwrap()
}

fn sphere(c: Vec3, r: f64) -> MemberSphere {
    MemberSphere { center: c, radius: r }
}

/// Two touching spheres of radius 1/2 along x: exact mass properties, I_y = I_z exactly.
fn dumbbell() -> ClumpShape {
    ClumpShape::new(ClumpTemplate {
        name: "dumbbell".into(),
        spheres: vec![sphere([0.0; 3], 0.5), sphere([1.0, 0.0, 0.0], 0.5)],
    })
    .unwrap()
}

/// Three touching spheres of different sizes: an asymmetric top with exact mass properties.
fn asymmetric() -> ClumpShape {
    ClumpShape::new(ClumpTemplate {
        name: "asymmetric".into(),
        spheres: vec![sphere([0.0; 3], 0.5), sphere([1.0, 0.0, 0.0], 0.5), sphere([0.0, 0.8, 0.0], 0.3)],
    })
    .unwrap()
}

fn body_frame_omega(sim: &Simulation, b: usize) -> Vec3 {
    let bd = sim.bodies();
    let r = quat::to_matrix(bd.orientation[b]);
    let lb = quat::mat_t_vec(&r, bd.angular_momentum[b]);
    let i = bd.inertia[b];
    [lb[0] / i[0], lb[1] / i[1], lb[2] / i[2]]
}

/// A clump whose body-frame angular velocity is `omega_body` at orientation `q_body` (body frame
/// = principal frame), with the template orientation that gives it.
fn free_body(shape: &ClumpShape, omega_body: Vec3, q_body: Quat, dt: f64) -> Simulation {
    let mut sim = open_sim(hooke(1e3, 0.0, 0.0), [0.0; 3]);
    let q_template = quat::mul(q_body, quat::conj(shape.principal_to_template));
    let omega = quat::mat_vec(&quat::to_matrix(q_body), omega_body);
    let mut c = ClumpSpec::new(shape, 0.01, [0.0; 3], q_template);
    c.angular_velocity = omega;
    sim.add_clump(&c).unwrap();
    sim.set_time_step(dt).unwrap();
    sim
}

/// The torque-free symmetric top: the symmetry axis precesses about the fixed angular momentum
/// L at Ω = |L| / I_⊥ (e.g. Goldstein, Poole & Safko 2002, Sec. 5.6).
#[test]
fn symmetric_top_precesses_at_the_analytic_rate() {
    let shape = dumbbell();
    let q0 = quat::from_axis_angle([0.6, 0.0, 0.8], 0.7);
    let dt = 2e-5;
    let mut sim = free_body(&shape, [40.0, 12.0, -5.0], q0, dt);
    let bd = sim.bodies();
    let (i_axis, i_perp) = (bd.inertia[0][0], bd.inertia[0][1]);
    assert_eq!(bd.inertia[0][1], bd.inertia[0][2], "the dumbbell is an exact symmetric top");
    assert!(i_axis < i_perp);
    let l = bd.angular_momentum[0];
    let ln = norm(l);
    let lhat = scale(l, 1.0 / ln);
    let omega_precession = ln / i_perp;
    // Two axes perpendicular to L to read the azimuth of the symmetry axis.
    let e1 = {
        let t = cross(lhat, [1.0, 0.0, 0.0]);
        scale(t, 1.0 / norm(t))
    };
    let e2 = cross(lhat, e1);
    let axis =
        |sim: &Simulation| quat::mat_vec(&quat::to_matrix(sim.bodies().orientation[0]), [1.0, 0.0, 0.0]);
    let steps = (2.0 * 2.0 * PI / omega_precession / dt) as usize; // two precession periods
    let (mut phi_prev, mut turns) = (f64::NAN, 0.0);
    let (mut sx, mut sy, mut sxx, mut sxy, mut n) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let cone = dot(axis(&sim), lhat);
    let mut cone_dev = 0.0f64;
    for k in 0..=steps {
        if k > 0 {
            sim.step().unwrap();
        }
        let a = axis(&sim);
        cone_dev = cone_dev.max((dot(a, lhat) - cone).abs());
        let phi = dot(a, e2).atan2(dot(a, e1));
        if phi_prev.is_finite() && phi < phi_prev - PI {
            turns += 2.0 * PI;
        }
        phi_prev = phi;
        let (t, y) = (sim.time(), phi + turns);
        sx += t;
        sy += y;
        sxx += t * t;
        sxy += t * y;
        n += 1.0;
    }
    let slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    let rel = (slope - omega_precession).abs() / omega_precession;
    // Measured at this Δt: 8.6e-10 and 1.2e-8.
    assert!(cone_dev < 1e-7, "the cone angle about L drifts by {cone_dev:e}");
    assert!(rel < 1e-6, "precession {slope} rad/s against |L|/I_perp = {omega_precession} (rel {rel:e})");
    // L is exactly the initial one (no torque acts).
    assert_eq!(sim.bodies().angular_momentum[0], l);
}

/// Complete elliptic integral of the first kind K(k) by the arithmetic-geometric mean
/// (Abramowitz & Stegun 17.6): K = π / (2 AGM(1, √(1 − k²))).
fn elliptic_k(k: f64) -> f64 {
    let (mut a, mut b) = (1.0f64, (1.0 - k * k).sqrt());
    for _ in 0..40 {
        let (an, bn) = (0.5 * (a + b), (a * b).sqrt());
        a = an;
        b = bn;
    }
    PI / (2.0 * a)
}

/// The intermediate-axis theorem: spun about its intermediate axis with a small perturbation,
/// the body flips; the body-frame ω₂ = A sn(λt) changes sign every 2K(k)/λ, with
/// λ² = (I₃ − I₂)(M² − 2EI₁)/(I₁I₂I₃) and k² = (I₂ − I₁)(2EI₃ − M²)/((I₃ − I₂)(M² − 2EI₁)) for
/// M² > 2EI₂ (indices 1 and 3 exchanged otherwise; Landau & Lifshitz, *Mechanics*, Sec. 37).
/// Spun about the largest or the smallest axis, it does not flip.
#[test]
fn dzhanibekov_flip_has_the_elliptic_period() {
    let shape = asymmetric();
    let dt = 1e-5;
    let mut sim = free_body(&shape, [0.05, 30.0, 0.3], quat::from_axis_angle([0.0, 0.0, 1.0], 0.3), dt);
    let i = sim.bodies().inertia[0];
    assert!(i[0] < i[1] && i[1] < i[2], "three distinct moments {i:?}");
    let w = body_frame_omega(&sim, 0);
    let e2 = (0..3).map(|k| i[k] * w[k] * w[k]).sum::<f64>(); // 2E
    let m2 = (0..3).map(|k| (i[k] * w[k]).powi(2)).sum::<f64>();
    let (i1, i2, i3) = if m2 > e2 * i[1] { (i[0], i[1], i[2]) } else { (i[2], i[1], i[0]) };
    let lambda = ((i3 - i2) * (m2 - e2 * i1) / (i1 * i2 * i3)).abs().sqrt();
    let k2 = ((i2 - i1) * (e2 * i3 - m2) / ((i3 - i2) * (m2 - e2 * i1))).abs();
    let half_period = 2.0 * elliptic_k(k2.sqrt()) / lambda;
    // Zero crossings of ω₂ (linear interpolation between steps).
    let mut crossings = Vec::new();
    let mut prev = (sim.time(), w[1]);
    let steps = (3.2 * half_period / dt) as usize;
    for _ in 0..steps {
        sim.step().unwrap();
        let w2 = body_frame_omega(&sim, 0)[1];
        if w2.signum() != prev.1.signum() {
            crossings.push(prev.0 + (sim.time() - prev.0) * prev.1 / (prev.1 - w2));
        }
        prev = (sim.time(), w2);
    }
    assert!(crossings.len() >= 3, "the body flips ({} crossings in {steps} steps)", crossings.len());
    for pair in crossings.windows(2) {
        let got = pair[1] - pair[0];
        let rel = (got - half_period).abs() / half_period;
        assert!(rel < 1e-4, "half period {got} s against 2K/λ = {half_period} s (rel {rel:e})");
    }
    // Energy: bounded error of a symplectic scheme.
    let w = body_frame_omega(&sim, 0);
    let e_end = (0..3).map(|k| i[k] * w[k] * w[k]).sum::<f64>();
    assert!((e_end - e2).abs() / e2 < 1e-6);
    // About the largest and the smallest axis the rotation is stable: ω keeps its sign.
    for spin in [[0.05, 0.3, 30.0], [30.0, 0.3, 0.05]] {
        let axis = if spin[2] > 1.0 { 2 } else { 0 };
        let mut s = free_body(&shape, spin, quat::IDENTITY, dt);
        for _ in 0..steps {
            s.step().unwrap();
            let w = body_frame_omega(&s, 0);
            assert!(w[axis] > 29.0, "about axis {axis} the spin stays ({w:?})");
        }
    }
}

/// The largest rotational-energy error over a fixed time of a tumbling asymmetric body.
fn max_energy_error(dt: f64) -> f64 {
    let shape = asymmetric();
    let mut sim = free_body(&shape, [20.0, 25.0, -15.0], quat::from_axis_angle([0.3, 0.9, 0.3], 1.0), dt);
    let e0 = sim.thermo().rotational_energy;
    let mut worst = 0.0f64;
    let steps = (0.5 / dt) as usize;
    for _ in 0..steps {
        sim.step().unwrap();
        worst = worst.max((sim.thermo().rotational_energy - e0).abs() / e0);
    }
    worst
}

#[test]
fn the_energy_error_of_the_free_rotation_is_second_order() {
    let (a, b) = (max_energy_error(4e-4), max_energy_error(2e-4));
    let order = (a / b).log2();
    assert!((1.8..2.2).contains(&order), "errors {a:e}, {b:e}: order {order}");
    assert!(a < 1e-3, "{a:e}");
}

/// A frictionless elastic gas of thesis angular clumps and spheres in a closed box of walls
/// far away: linear and angular momentum are conserved to round-off (the contact forces are
/// central, the kicks add Σ x_i × f_i = 0, the drift and the free rotation keep X × MV and L),
/// and the total energy (kinetic + ½ kn δ²) to second order in the time step.
fn clump_gas(dt_factor: f64) -> (Simulation, f64) {
    let shape = ClumpShape::new(ClumpTemplate::thesis_angular()).unwrap();
    let kn = 500.0;
    let mut sim = open_sim(hooke(kn, 0.0, 0.0), [0.0; 3]);
    let d = 0.02;
    let s = shape.scale_for_volume(d);
    let domain = Domain { lo: [-0.1; 3], hi: [0.1; 3], periodic: [false; 3] };
    let holder = 2.0 * shape.bounding_radius() * s;
    let placed = random_packing(
        &domain,
        [-0.1; 3],
        [0.1; 3],
        &[SizeClass { diameter: holder, count: 120 }],
        0.0,
        5,
        100_000,
    )
    .unwrap();
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(11);
    for (k, p) in placed.iter().enumerate() {
        let u = [rng.random(), rng.random(), rng.random()];
        let v: Vec3 = std::array::from_fn(|_| 0.4 * (rng.random::<f64>() - 0.5) - 0.0 * p.position[0]);
        let w: Vec3 = std::array::from_fn(|_| 20.0 * (rng.random::<f64>() - 0.5));
        if k % 4 == 3 {
            let mut sp = ParticleSpec::new(p.position, 0.5 * d);
            sp.velocity = v;
            sp.spin = w;
            sim.add_particle(sp).unwrap();
        } else {
            let mut c = ClumpSpec::new(&shape, s, p.position, quat::uniform_random(u));
            // Towards the centre, so that they collide.
            c.velocity = sub(v, scale(p.position, 1.5));
            c.angular_velocity = w;
            sim.add_clump(&c).unwrap();
        }
    }
    let dt = dt_factor * sim.critical_time_step();
    sim.set_time_step(dt).unwrap();
    (sim, kn)
}

fn total_energy(sim: &Simulation, kn: f64) -> f64 {
    let t = sim.thermo();
    let springs: f64 = sim.contacts().map(|c| 0.5 * kn * c.overlap * c.overlap).sum();
    t.kinetic_energy + t.rotational_energy + springs
}

#[test]
fn a_frictionless_gas_of_clumps_conserves_momenta_exactly_and_energy_to_second_order() {
    let run = |f: f64| {
        let (mut sim, kn) = clump_gas(f);
        let (p0, l0, e0) = (sim.momentum(), sim.angular_momentum(), total_energy(&sim, kn));
        let (pscale, lscale) =
            (sim.bodies().mass.iter().sum::<f64>() * 0.2, sim.bodies().mass.iter().sum::<f64>() * 0.2 * 0.08);
        let mut worst = 0.0f64;
        let mut contacts = 0;
        let steps = (0.6 / sim.time_step()) as usize;
        for _ in 0..steps {
            sim.step().unwrap();
            contacts += sim.thermo().contacts;
            worst = worst.max((total_energy(&sim, kn) - e0).abs() / e0);
            let (p, l) = (sim.momentum(), sim.angular_momentum());
            for c in 0..3 {
                assert!((p[c] - p0[c]).abs() < 1e-12 * pscale, "momentum {p:?} from {p0:?}");
                assert!((l[c] - l0[c]).abs() < 1e-11 * lscale, "angular momentum {l:?} from {l0:?}");
            }
        }
        // About 260 collisions.
        assert!(contacts > 3000, "the gas must collide ({contacts} contact-steps)");
        worst
    };
    // The largest error of a run is one contact event, a different one at each Δt once the
    // chaotic trajectories diverge, so single halvings scatter (measured: 4.5e-4, 8.2e-5,
    // 3.8e-5, 1.3e-5 for Δt … Δt/8: ratios 5.5, 2.2, 3.0); over the three halvings together the
    // order is 1.72. The clean order of one contact event is in the next test.
    let (a, b) = (run(0.04), run(0.005));
    let order = (a / b).log2() / 3.0;
    assert!(order > 1.5, "energy errors {a:e}, {b:e}: order {order}");
}

/// Two thesis angular clumps, spinning, collide off-centre (frictionless, elastic): the
/// largest energy error of the run falls as Δt² (no chaos to scatter it: one event).
#[test]
fn the_energy_error_of_a_clump_collision_is_second_order() {
    let shape = ClumpShape::new(ClumpTemplate::thesis_angular()).unwrap();
    let kn = 500.0;
    let err = |f: f64| {
        let mut sim = open_sim(hooke(kn, 0.0, 0.0), [0.0; 3]);
        let d = 0.02;
        let s = shape.scale_for_volume(d);
        let mut a = ClumpSpec::new(&shape, s, [-0.02, 0.003, 0.0], quat::uniform_random([0.2, 0.4, 0.6]));
        a.velocity = [0.3, 0.0, 0.01];
        a.angular_velocity = [3.0, -5.0, 8.0];
        sim.add_clump(&a).unwrap();
        let mut b = ClumpSpec::new(&shape, s, [0.02, -0.004, 0.002], quat::uniform_random([0.7, 0.1, 0.9]));
        b.velocity = [-0.3, 0.0, 0.0];
        b.angular_velocity = [-4.0, 2.0, 1.0];
        sim.add_clump(&b).unwrap();
        sim.set_time_step(f * sim.critical_time_step()).unwrap();
        let e0 = total_energy(&sim, kn);
        let mut touched = 0;
        let mut worst = 0.0f64;
        while sim.time() < 0.3 {
            sim.step().unwrap();
            touched += sim.thermo().contacts;
            worst = worst.max(((total_energy(&sim, kn) - e0) / e0).abs());
        }
        assert!(touched > 0 && sim.thermo().contacts == 0, "one collision, over by the end");
        worst
    };
    // Each member pair's contact onset is a kink of the Hooke force, whose error depends on
    // where in a step it falls, so single halvings scatter (measured ratios 3.0, 6.5, 3.6, 3.5,
    // 4.7, 3.2 from 0.04 to 0.000625 × the critical step); the least-squares order over five
    // steps is the test.
    let fs = [0.02, 0.01, 0.005, 0.0025, 0.00125];
    let pts: Vec<(f64, f64)> = fs.iter().map(|&f| (f64::ln(f), err(f).ln())).collect();
    let n = pts.len() as f64;
    let (sx, sy) = (pts.iter().map(|p| p.0).sum::<f64>(), pts.iter().map(|p| p.1).sum::<f64>());
    let sxx = pts.iter().map(|p| p.0 * p.0).sum::<f64>();
    let sxy = pts.iter().map(|p| p.0 * p.1).sum::<f64>();
    let order = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    assert!((1.8..2.3).contains(&order), "order {order} from {pts:?}");
}

/// A dumbbell lying flat falls onto a frictionless wall: both members touch at once, each
/// contact with the clump's mass as its effective mass, so the centre of mass obeys
/// M ẍ = −2kn x − 2Mγn ẋ: restitution e = exp(−γn π/ω_d), ω_d = √(2kn/M − γn²), contact time
/// π/ω_d; it does not start to turn.
#[test]
fn a_flat_dumbbell_bounces_with_the_hand_calculated_restitution() {
    let shape = dumbbell();
    let (kn, gamma_n) = (2e3, 60.0);
    let mut sim = open_sim(hooke(kn, gamma_n, 0.0), [0.0; 3]);
    sim.add_wall(PlaneWall::new([0.0; 3], [0.0, 0.0, 1.0], 0.0)).unwrap();
    let s = 0.02;
    let mut c = ClumpSpec::new(&shape, s, [0.0, 0.0, 0.5 * s + 1e-4], quat::IDENTITY);
    c.velocity = [0.0, 0.0, -0.5];
    sim.add_clump(&c).unwrap();
    let m = sim.bodies().mass[0];
    let wd = (2.0 * kn / m - gamma_n * gamma_n).sqrt();
    sim.set_time_step(PI / wd / 2000.0).unwrap();
    let (mut t_in, mut t_out) = (None, None);
    while t_out.is_none() {
        sim.step().unwrap();
        let touching = sim.thermo().wall_contacts;
        if touching == 2 && t_in.is_none() {
            t_in = Some(sim.time());
        }
        if touching == 0 && t_in.is_some() {
            t_out = Some(sim.time());
        }
        assert!(touching != 1, "both members touch together");
        assert!(sim.time() < 1.0);
    }
    let v = sim.bodies().velocity[0][2];
    let e = (-gamma_n * PI / wd).exp();
    assert!((v / 0.5 - e).abs() < 2e-3, "restitution {} against {e}", v / 0.5);
    let tc = t_out.unwrap() - t_in.unwrap();
    assert!((tc - PI / wd).abs() < 2e-3 * PI / wd, "contact time {tc} against {}", PI / wd);
    assert!(norm(sim.bodies().angular_velocity[0]) < 1e-9);
}

/// A tilted dumbbell hits an elastic frictionless wall with its lower member: in the limit of a
/// short contact the normal velocity of the contact reverses, through the impulse
/// J = 2 m* u_n with 1/m* = 1/M + (r × n)²/I_⊥; then ΔV = J n / M and Δω = (r × J n)/I_⊥.
#[test]
fn a_tilted_dumbbell_bounces_as_the_impulse_calculation_says() {
    let shape = dumbbell();
    let kn = 1e7; // stiff: the clump turns little during the contact
    let mut sim = open_sim(hooke(kn, 0.0, 0.0), [0.0; 3]);
    sim.add_wall(PlaneWall::new([0.0; 3], [0.0, 0.0, 1.0], 0.0)).unwrap();
    let s = 0.02;
    let tilt = 30f64.to_radians();
    // Rotating the x axis by −30° about y lifts its +x end: the −x member is the lower one.
    let q = quat::from_axis_angle([0.0, 1.0, 0.0], -tilt);
    let rad = 0.5 * s;
    let z0 = rad * tilt.sin() + rad + 1e-4;
    let mut c = ClumpSpec::new(&shape, s, [0.0, 0.0, z0], q);
    c.velocity = [0.0, 0.0, -1.0];
    sim.add_clump(&c).unwrap();
    let bd = sim.bodies();
    let (m, i_perp) = (bd.mass[0], bd.inertia[0][1]);
    // Arm of the lower member from the centre of mass.
    let r = [-rad * tilt.cos(), 0.0, -rad * tilt.sin()];
    let rn = cross(r, [0.0, 0.0, 1.0]);
    let m_star = 1.0 / (1.0 / m + dot(rn, rn) / i_perp);
    let j = 2.0 * m_star * 1.0;
    let (vz, wy) = (-1.0 + j / m, rn[1] * j / i_perp);
    sim.set_time_step(0.02 * PI * (m_star / kn).sqrt()).unwrap();
    let mut touched = false;
    loop {
        sim.step().unwrap();
        let n = sim.thermo().wall_contacts;
        touched |= n > 0;
        if touched && n == 0 {
            break;
        }
        assert!(sim.time() < 0.1);
    }
    let bd = sim.bodies();
    let (v, w) = (bd.velocity[0], bd.angular_velocity[0]);
    // Measured: V_z 0.30190 against 0.30233, ω_y 80.570 against 80.561 rad/s (the clump
    // turns by a few milliradians during the contact).
    assert!((v[2] - vz).abs() < 3e-3 * vz.abs(), "V_z {} against {vz}", v[2]);
    assert!((w[1] - wy).abs() < 3e-3 * wy.abs(), "ω_y {} against {wy}", w[1]);
    assert!(v[0].abs() < 1e-12 && v[1].abs() < 1e-12 && w[0].abs() < 1e-9 && w[2].abs() < 1e-9);
    // Elastic and frictionless: the kinetic energy is back.
    let t = sim.thermo();
    let e0 = 0.5 * m;
    let rel = (t.kinetic_energy + t.rotational_energy - e0).abs() / e0;
    assert!(rel < 1e-3, "kinetic energy changed by {rel:e}");
}

/// Thesis angular clumps (and some spheres) settling under gravity on a frictional floor in a
/// box periodic in x and y, with more than two force chunks of spheres.
fn settling_clumps(seed: u64) -> Simulation {
    let shape = ClumpShape::new(ClumpTemplate::thesis_angular()).unwrap();
    let d = 0.01;
    let s = shape.scale_for_volume(d);
    let holder = 2.0 * shape.bounding_radius() * s;
    let (lx, ly) = (0.2, 0.2);
    let domain = Domain { lo: [0.0; 3], hi: [lx, ly, 0.5], periodic: [true, true, false] };
    let placed = random_packing(
        &domain,
        [0.0, 0.0, 0.0],
        [lx, ly, 0.3],
        &[SizeClass { diameter: holder, count: 1700 }],
        0.0,
        seed,
        1_000_000,
    )
    .unwrap();
    let mut material = Material::thesis_table_3_1();
    material.youngs_modulus = 5e6;
    let mut cfg = SimConfig::new(domain, material, d);
    cfg.gravity = [0.0, 0.0, -9.81];
    cfg.sort_interval = 2;
    let mut sim = Simulation::new(cfg).unwrap();
    sim.add_wall(PlaneWall::new([0.0, 0.0, -0.001], [0.0, 0.0, 1.0], 0.5)).unwrap();
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
    for (k, p) in placed.iter().enumerate() {
        let v: Vec3 = std::array::from_fn(|_| 0.5 * (rng.random::<f64>() - 0.5));
        if k % 10 == 0 {
            let mut sp = ParticleSpec::new(p.position, 0.5 * d);
            sp.velocity = v;
            sim.add_particle(sp).unwrap();
        } else {
            let u = [rng.random(), rng.random(), rng.random()];
            let mut c = ClumpSpec::new(&shape, s, p.position, quat::uniform_random(u));
            c.velocity = v;
            c.angular_velocity = std::array::from_fn(|_| 20.0 * (rng.random::<f64>() - 0.5));
            sim.add_clump(&c).unwrap();
        }
    }
    sim.set_time_step_from_safety_factor(0.25).unwrap();
    sim
}

fn fingerprint(sim: &Simulation) -> Vec<u64> {
    let mut v = sim.particles.state_bits();
    let bd = sim.bodies();
    for b in 0..bd.len() {
        for c in [bd.position[b], bd.velocity[b], bd.angular_momentum[b], bd.force[b], bd.torque[b]] {
            v.extend(c.iter().map(|x| x.to_bits()));
        }
        v.extend(bd.orientation[b].iter().map(|x| x.to_bits()));
    }
    v.push(sim.time().to_bits());
    v
}

#[test]
fn clumps_restart_bit_identically_and_do_not_depend_on_the_thread_count() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut a = settling_clumps(3);
            assert!(a.particles.len() > 2 * granflow_dem::FORCE_CHUNK, "{} spheres", a.particles.len());
            a.run(1500).unwrap();
            let bytes = checkpoint::to_bytes(&a, b"").unwrap();
            a.run(1000).unwrap();
            let (mut b, _) = checkpoint::from_bytes(&bytes).unwrap();
            b.run(1000).unwrap();
            assert!(a.thermo().contacts > 500, "the window must include contacts");
            assert!(a.rebuild_count() > 5, "and neighbour rebuilds with re-sorts");
            assert_eq!(fingerprint(&a), fingerprint(&b), "restored run differs ({threads} threads)");
            fingerprint(&a)
        })
    };
    assert_eq!(run(1), run(2));
}

/// Members of one clump never interact, and the health check does not take their designed
/// overlaps for blown-up contacts.
#[test]
fn members_of_one_clump_do_not_touch_each_other() {
    let shape = ClumpShape::new(ClumpTemplate::thesis_angular()).unwrap();
    let mut sim = open_sim(hooke(1e3, 0.0, 0.5), [0.0; 3]);
    sim.add_clump(&ClumpSpec::new(&shape, 0.01, [0.0; 3], quat::IDENTITY)).unwrap();
    sim.set_time_step(1e-5).unwrap();
    sim.run(20).unwrap();
    sim.check_health().unwrap();
    assert_eq!(sim.thermo().contacts, 0);
    assert_eq!(sim.bodies().force[0], [0.0; 3]);
    assert_eq!(sim.particles.body, vec![1, 1, 1]);
    // The members' volumes, each times its share, sum to the clump's volume.
    let v: f64 = (0..3).map(|k| sim.volume_share(k) * 4.0 / 3.0 * PI * sim.particles.radius[k].powi(3)).sum();
    assert!((v - sim.bodies().volume[0]).abs() < 1e-15 * v.max(1e-30) + 1e-20);
    assert!(sim.volume_share(0) < 1.0 && sim.volume_share(0) > 0.9);
    // A member cannot leave its clump's motion or change its size.
    let g = sim.add_group("plate", granflow_dem::Motion::Prescribed, [0.0; 3]);
    assert!(sim.set_particle_group(0, g).unwrap_err().to_string().contains("member of clump"));
    assert!(sim.set_radius(0, 0.02).is_err());
}

/// A clump crossing a periodic boundary keeps its shape (member separations by minimum image
/// equal the template's) and collides with a clump on the other side of the boundary.
#[test]
fn clumps_cross_periodic_boundaries_whole_and_collide_across_them() {
    let shape = ClumpShape::new(ClumpTemplate::thesis_angular()).unwrap();
    let domain = Domain { lo: [0.0; 3], hi: [0.1; 3], periodic: [true; 3] };
    let mut cfg = SimConfig::new(domain, Material::thesis_table_3_1(), 0.01);
    cfg.contact = hooke(500.0, 0.0, 0.0);
    let mut sim = Simulation::new(cfg).unwrap();
    let s = shape.scale_for_volume(0.01);
    let mut a = ClumpSpec::new(&shape, s, [0.092, 0.05, 0.05], quat::uniform_random([0.3, 0.6, 0.1]));
    a.velocity = [0.5, 0.0, 0.0];
    a.angular_velocity = [0.0, 10.0, 3.0];
    sim.add_clump(&a).unwrap();
    let mut b = ClumpSpec::new(&shape, s, [0.012, 0.051, 0.049], quat::uniform_random([0.8, 0.2, 0.5]));
    b.velocity = [-0.5, 0.0, 0.0];
    sim.add_clump(&b).unwrap();
    sim.set_time_step(0.02 * sim.critical_time_step()).unwrap();
    let p0 = sim.momentum();
    let separation = |sim: &Simulation, i: usize, j: usize| {
        let d = sim.config().domain.minimum_image(sub(sim.particles.position[i], sim.particles.position[j]));
        norm(d)
    };
    let template: Vec<f64> = (0..3).map(|j| separation(&sim, 0, j)).collect();
    let mut contacts = 0;
    while sim.time() < 0.2 {
        sim.step().unwrap();
        contacts += sim.thermo().contacts;
        for (j, &t) in template.iter().enumerate() {
            let (i0, ij) = (sim.index_of(1).unwrap(), sim.index_of(1 + j as u32).unwrap());
            assert!((separation(&sim, i0, ij) - t).abs() < 1e-12, "clump 0 deformed");
        }
    }
    assert!(contacts > 0, "the clumps meet across the boundary");
    let bd = sim.bodies();
    // Clump a has id 1 (its first member's), b id 4; their indices follow the sphere sort.
    let (ia, ib) = (sim.clump_index(1).unwrap(), sim.clump_index(4).unwrap());
    assert!(bd.velocity[ia][0] < 0.0 && bd.velocity[ib][0] > 0.0, "they bounced: {:?}", bd.velocity);
    for (c, x) in bd.position.iter().flatten().enumerate() {
        assert!((-0.01..0.11).contains(x), "centre {c} wrapped into the box: {x}");
    }
    let p = sim.momentum();
    for c in 0..3 {
        assert!((p[c] - p0[c]).abs() < 1e-15, "momentum {p:?} from {p0:?}");
    }
}
