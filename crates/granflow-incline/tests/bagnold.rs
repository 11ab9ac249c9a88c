//! The analytic check of the machinery: μ(I) (Jop, Forterre & Pouliquen 2006) has no granular
//! temperature, so the energy equation is dropped; with a no-slip base, steady flow on a slope θ
//! has τ/σz = tan θ everywhere, hence I = I_θ with μ(I_θ) = tan θ, a uniform solid fraction
//! φ = φ(I_θ), and γ̇ = (I_θ/d) (σz/ρ)^{1/2}. With σz = ρ g cos θ (φ (H − z) + c d), where
//! c d = (π/6)(φ/φ_max)^{2/3} d is the surface load of Eq. 6.21a, integration gives
//!
//! u(z) = (I_θ/d) (g cos θ)^{1/2} (2/(3φ)) [s(0)^{3/2} − s(z)^{3/2}],  s(z) = φ (H − z) + c d,
//!
//! which for c → 0 is the Bagnold profile u = (2/3) I_θ (φ g cos θ)^{1/2}/d (H^{3/2} − (H − z)^{3/2}),
//! u ∝ 1 − (1 − Z)^{3/2} (GDR MiDi 2004; Silbert et al. 2001).

mod common;

use common::solved;
use granflow_incline::{Boundary, FlowModel, Geometry, InclineProblem, Profile};
use granflow_rheology::MuI;

const THETA_DEG: f64 = 25.0;

fn mu_i_problem(nodes: usize, depth_ratio: f64) -> InclineProblem {
    InclineProblem {
        model: FlowModel::MuI(MuI::JOP_2006),
        geometry: Geometry {
            inclination: THETA_DEG.to_radians(),
            depth_ratio,
            nodes,
            diameter: 0.001,
            density: 2500.0,
            gravity: 9.81,
        },
        boundary: Boundary { specularity: 0.0, wall_restitution: 1.0, wall_friction_angle: 0.0 },
    }
}

/// I_θ and φ(I_θ) from the model's own closed forms (Jop et al. 2006, Eq. 2; linear dilatancy).
fn i_theta_phi() -> (f64, f64) {
    let m = MuI::JOP_2006;
    let i = m.inertial_number_for_friction(THETA_DEG.to_radians().tan()).unwrap();
    (i, m.solid_fraction_for_inertial_number(i))
}

/// The analytic û(Z) with the surface load.
fn analytic(p: &InclineProblem, z_hat: f64) -> f64 {
    let g = &p.geometry;
    let (i, phi) = i_theta_phi();
    let h = p.depth();
    let c = std::f64::consts::PI / 6.0 * (phi / MuI::JOP_2006.max_solid_fraction).powf(2.0 / 3.0);
    let s = |z: f64| phi * (h - z) + c * g.diameter;
    let u = i / g.diameter * (g.gravity * g.inclination.cos()).sqrt() * 2.0 / (3.0 * phi)
        * (s(0.0).powf(1.5) - s(z_hat * h).powf(1.5));
    u / p.velocity_scale()
}

fn profile(nodes: usize, depth_ratio: f64) -> (InclineProblem, Profile) {
    let p = mu_i_problem(nodes, depth_ratio);
    let r = solved(&p);
    (p, r.profile().unwrap())
}

#[test]
fn uniform_solid_fraction_at_i_theta() {
    let (_, phi) = i_theta_phi();
    let (_, prof) = profile(40, 39.0);
    // Every node above the base carries both momentum rows, whose ratio fixes μ(I) = tan θ: φ(I_θ) to
    // the solver tolerance (the base node has the no-slip row instead of x-momentum).
    for q in &prof.points[1..] {
        assert!(
            (q.solid_fraction - phi).abs() < 1e-11,
            "Z = {}: v_s = {} vs φ = {phi}",
            q.height_hat,
            q.solid_fraction
        );
    }
    // No slip: the base row is û = 0, converged to the tolerance.
    assert!(prof.slip_velocity_hat().abs() < 1e-10, "{}", prof.slip_velocity_hat());
}

#[test]
fn velocity_converges_to_the_analytic_profile_at_second_order() {
    let mut errors = Vec::new();
    for nodes in [41, 81, 161] {
        let (p, prof) = profile(nodes, 39.0);
        let top = analytic(&p, 1.0);
        let err = prof
            .points
            .iter()
            .map(|q| (q.velocity_hat - analytic(&p, q.height_hat)).abs())
            .fold(0.0, f64::max)
            / top;
        errors.push(err);
    }
    eprintln!("relative max error in û: {errors:?}");
    for w in errors.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!((1.8..=2.2).contains(&order), "order {order} from {errors:?}");
    }
    assert!(errors[2] < 1e-3, "{errors:?}");
}

#[test]
fn thick_layer_gives_the_bagnold_shape_and_magnitude() {
    // h = 2000: the surface load is c d/(φ H) ≈ 5e-4 of the overburden at the base, so the profile is
    // Bagnold's to that order; N = 401 puts the discretisation error below it too.
    let (p, prof) = profile(401, 2000.0);
    let (i, phi) = i_theta_phi();
    let g = &p.geometry;
    let h = p.depth();
    let top = prof.surface_velocity_hat();
    let u_bagnold = |z: f64| {
        2.0 / 3.0 * i * (phi * g.gravity * g.inclination.cos()).sqrt() / g.diameter
            * (h.powf(1.5) - (h - z).powf(1.5))
    };
    let (mut worst_shape, mut worst_u) = (0.0f64, 0.0f64);
    for q in &prof.points {
        let shape = 1.0 - (1.0 - q.height_hat).powf(1.5);
        let d_shape = (q.velocity_hat / top - shape).abs();
        // Shape: the surface load shifts the normalised profile by O(c d/(φ H)) ≈ 5e-4.
        assert!(d_shape < 5e-4, "Z = {}: û/û_s = {} vs {shape}", q.height_hat, q.velocity_hat / top);
        let d_u = (q.velocity - u_bagnold(q.height)).abs() / u_bagnold(h);
        worst_shape = worst_shape.max(d_shape);
        worst_u = worst_u.max(d_u);
        // Magnitude: (3/2) c d/(φ H) ≈ 7e-4 from the surface load, plus the discretisation error.
        assert!(
            d_u < 1e-3,
            "Z = {}: u = {} m/s vs Bagnold {}",
            q.height_hat,
            q.velocity,
            u_bagnold(q.height)
        );
    }
    eprintln!("largest deviation from Bagnold: shape {worst_shape:.2e}, magnitude {worst_u:.2e}");
}
