//! Helpers shared by the integration tests: binary impacts and their measurements.
#![allow(dead_code)]

use granflow_dem::{
    ContactModel, Domain, HertzDamping, Material, Mixing, ParticleSpec, PlaneWall, SimConfig, Simulation,
    WallMaterial,
};

/// A material from (E, ν, ρ, μ, ε).
pub fn mat(e: f64, nu: f64, rho: f64, mu: f64, eps: f64) -> Material {
    Material { density: rho, youngs_modulus: e, poisson_ratio: nu, friction: mu, restitution: eps }
}

/// Hertz effective modulus of two materials, Johnson (1985) Eq. 4.22 (rigid wall: `b = None`).
pub fn e_star(a: &Material, b: Option<&Material>) -> f64 {
    let ia = (1.0 - a.poisson_ratio.powi(2)) / a.youngs_modulus;
    let ib = b.map(|b| (1.0 - b.poisson_ratio.powi(2)) / b.youngs_modulus).unwrap_or(0.0);
    1.0 / (ia + ib)
}

/// ∫₀¹ (1 − x^{5/2})^{-1/2} dx (= √π Γ(7/5)/Γ(9/10) ≈ 1.4716), by Simpson's rule after
/// x = 1 − u² (which removes the end-point singularity). Hertz impact duration = 2 I δmax / v.
pub fn hertz_duration_integral() -> f64 {
    let n = 200_000;
    let f = |u: f64| -> f64 {
        let x: f64 = 1.0 - u * u;
        let g = 1.0 - x.powf(2.5);
        if u == 0.0 { 2.0 / 2.5f64.sqrt() } else { 2.0 * u / g.sqrt() }
    };
    let h = 1.0 / n as f64;
    let mut s = f(0.0) + f(1.0);
    for k in 1..n {
        s += if k % 2 == 1 { 4.0 } else { 2.0 } * f(k as f64 * h);
    }
    s * h / 3.0
}

/// Analytic elastic Hertz impact (Johnson 1985, Sec. 11.4): (duration, max overlap, max force)
/// for effective mass `m`, radius `r`, modulus `e` and approach speed `v`.
pub fn hertz_impact(m: f64, r: f64, e: f64, v: f64) -> (f64, f64, f64) {
    let delta = (15.0 * m * v * v / (16.0 * e * r.sqrt())).powf(0.4);
    let force = 4.0 / 3.0 * e * r.sqrt() * delta.powf(1.5);
    let t = 2.0 * hertz_duration_integral() * delta / v;
    (t, delta, force)
}

/// What a binary collision did.
#[derive(Debug, Clone, Copy)]
pub struct Impact {
    /// Steps in contact × Δt.
    pub duration: f64,
    /// Largest overlap seen.
    pub max_overlap: f64,
    /// Largest normal force seen.
    pub max_force: f64,
    /// Steps in contact that were sliding.
    pub sliding_steps: usize,
    /// Steps in contact.
    pub contact_steps: usize,
}

/// An unbounded (non-periodic) simulation with the given species and law.
pub fn open_sim(species: Vec<Material>, damping: HertzDamping, mixing: Mixing) -> Simulation {
    let domain = Domain { lo: [-1.0; 3], hi: [1.0; 3], periodic: [false; 3] };
    let mut cfg = SimConfig::new(domain, species[0], 0.01);
    cfg.species = species;
    cfg.contact = ContactModel::HertzMindlin { damping, mixing };
    cfg.skin = 1e-4;
    Simulation::new(cfg).expect("valid set-up")
}

/// Steps until the contacts (pair or wall) have come and gone; returns the measurements.
pub fn run_collision(sim: &mut Simulation, max_steps: usize) -> Impact {
    let mut imp =
        Impact { duration: 0.0, max_overlap: 0.0, max_force: 0.0, sliding_steps: 0, contact_steps: 0 };
    let mut touched = false;
    for _ in 0..max_steps {
        sim.step().expect("step");
        let mut any = false;
        for c in sim.contacts() {
            any = true;
            imp.max_overlap = imp.max_overlap.max(c.overlap);
            imp.max_force = imp.max_force.max(c.normal_force);
            imp.sliding_steps += c.sliding as usize;
        }
        for c in sim.wall_contacts() {
            any = true;
            imp.max_overlap = imp.max_overlap.max(c.overlap);
            imp.max_force = imp.max_force.max(c.normal_force);
            imp.sliding_steps += c.sliding as usize;
        }
        if any {
            touched = true;
            imp.contact_steps += 1;
        } else if touched {
            imp.duration = imp.contact_steps as f64 * sim.time_step();
            return imp;
        }
    }
    panic!("collision did not finish in {max_steps} steps");
}

/// A sphere of radius `r` of species 0 just above a wall at y = 0 (normal +y), moving with
/// (vt, −vn, 0) and spinning with ωz = `spin`.
pub fn sphere_wall(
    material: Material,
    wall: WallMaterial,
    damping: HertzDamping,
    r: f64,
    vn: f64,
    vt: f64,
    spin: f64,
) -> Simulation {
    let mut sim = open_sim(vec![material], damping, Mixing::Hertz);
    let mut w = PlaneWall::new([0.0; 3], [0.0, 1.0, 0.0], material.friction);
    w.material = wall;
    sim.add_wall(w).expect("wall");
    let mut p = ParticleSpec::new([0.0, r * (1.0 + 1e-6), 0.0], r);
    p.velocity = [vt, -vn, 0.0];
    p.spin = [0.0, 0.0, spin];
    sim.add_particle(p).expect("particle");
    sim
}

/// Result of the reference sphere–rigid-wall impact.
#[derive(Debug, Clone, Copy)]
pub struct Rebound {
    /// Tangential centre velocity after the impact (m/s).
    pub vt: f64,
    /// Normal velocity after the impact (m/s, positive away from the wall).
    pub vn: f64,
    /// Spin ωz after the impact (rad/s).
    pub spin: f64,
}

/// Independent reference for an elastic oblique sphere–rigid-wall impact with the Hertz normal
/// force (4/3)E*√R δ^{3/2} and Mindlin's incremental tangential force dFs/dt = −8G*√(Rδ) v_c,
/// |Fs| ≤ μ Fn (thesis Eq. 3.1–3.2): the planar ODE in (δ, vn, vt, ωz, Fs) integrated with
/// classical RK4 at `steps` steps per Hertz duration, the Coulomb cap applied after each step.
/// Written from the equations, sharing no code with the engine.
#[allow(clippy::too_many_arguments)]
pub fn reference_wall_impact(m: &Material, r: f64, vn0: f64, vt0: f64, w0: f64, steps: usize) -> Rebound {
    let e = m.youngs_modulus / (1.0 - m.poisson_ratio.powi(2));
    let g = m.youngs_modulus / (2.0 * (1.0 + m.poisson_ratio)) / (2.0 - m.poisson_ratio);
    let mass = m.density * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
    let inertia = 0.4 * mass * r * r;
    let (tc, _, _) = hertz_impact(mass, r, e, vn0);
    let h = tc / steps as f64;
    let mu = m.friction;
    // y = [δ, vn (approach), vt, ω, Fs]
    let rhs = |y: [f64; 5]| -> [f64; 5] {
        let d = y[0].max(0.0);
        let fe = 4.0 / 3.0 * e * (r * d).sqrt() * d;
        let ks = 8.0 * g * (r * d).sqrt();
        let vc = y[2] + r * y[3];
        [y[1], -fe / mass, y[4] / mass, r * y[4] / inertia, -ks * vc]
    };
    let mut y = [0.0, vn0, vt0, w0, 0.0];
    loop {
        let k1 = rhs(y);
        let k2 = rhs(std::array::from_fn(|i| y[i] + 0.5 * h * k1[i]));
        let k3 = rhs(std::array::from_fn(|i| y[i] + 0.5 * h * k2[i]));
        let k4 = rhs(std::array::from_fn(|i| y[i] + h * k3[i]));
        let yn: [f64; 5] =
            std::array::from_fn(|i| y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        let d = yn[0].max(0.0);
        let cap = mu * 4.0 / 3.0 * e * (r * d).sqrt() * d;
        let mut yn = yn;
        if yn[4].abs() > cap {
            yn[4] = cap * yn[4].signum();
        }
        if yn[0] <= 0.0 && yn[1] < 0.0 {
            return Rebound { vt: yn[2], vn: -yn[1], spin: yn[3] };
        }
        y = yn;
    }
}
