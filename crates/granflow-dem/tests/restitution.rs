//! Binary-collision restitution of the two Hertz damping forms (thesis Eq. 3.3b; docs/thesis-conventions.md, "Damping of Eq. 3.3b with Hertz contacts") for the thesis
//! material (Table 3.1, d = 40 mm spheres, impact at 1 m/s): the calibrated form must deliver
//! the target within 1 %; the PFC form of thesis Eq. 3.3 is reported and checked against the
//! continuous-time prediction ε(α = 2β√(3/2)) of the dimensionless collision
//! (`contact::calibration`), which the engine's velocity-Verlet collision must reproduce.

mod common;

use common::*;
use granflow_dem::contact::calibration::pfc_delivered_restitution;
use granflow_dem::{HertzDamping, Material, Mixing, ParticleSpec};

/// Relative rebound speed of two spheres (R = 20 mm) meeting at 1 m/s. `steps_per_contact`:
/// Δt = (elastic Hertz duration)/steps; `None`: App. A.1's Δt = 0.25 × the Rayleigh step.
fn collide(m: Material, damping: HertzDamping, steps_per_contact: Option<f64>) -> f64 {
    let r = 0.02;
    let mut sim = open_sim(vec![m], damping, Mixing::Pfc);
    let mut a = ParticleSpec::new([-r * (1.0 + 1e-6), 0.0, 0.0], r);
    a.velocity = [0.5, 0.0, 0.0];
    let mut b = ParticleSpec::new([r * (1.0 + 1e-6), 0.0, 0.0], r);
    b.velocity = [-0.5, 0.0, 0.0];
    sim.add_particle(a).unwrap();
    sim.add_particle(b).unwrap();
    match steps_per_contact {
        Some(n) => {
            let mass = m.density * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
            let (tc, _, _) = hertz_impact(0.5 * mass, 0.5 * r, e_star(&m, Some(&m)), 1.0);
            sim.set_time_step(tc / n).unwrap();
        }
        None => {
            sim.set_time_step_from_safety_factor(0.25).unwrap();
        }
    }
    run_collision(&mut sim, 1_000_000);
    let (ia, ib) = (sim.index_of(1).unwrap(), sim.index_of(2).unwrap());
    (sim.particles.velocity[ib][0] - sim.particles.velocity[ia][0]) / 1.0
}

/// The table of docs/dem.md. Resolved collisions (200 steps per contact): the calibrated form
/// delivers the target within 1 % and the PFC form its continuous-time value within 1 %.
/// At App. A.1's step (0.25 × Rayleigh, ≈ 18 steps per contact at 1 m/s) the values are
/// reported: there the time discretisation itself shifts ε by up to ~2 % (half-step velocities
/// in the dashpot, as in PFC3D and LAMMPS).
#[test]
fn restitution_table_both_damping_forms() {
    println!(
        "| target ε | calibrated | PFC form (Eq. 3.3) | PFC continuous-time | calibrated, App. A.1 Δt | PFC form, App. A.1 Δt |"
    );
    println!("|---|---|---|---|---|---|");
    for eps in [0.1, 0.5, 0.75, 0.9] {
        let mut m = Material::thesis_table_3_1();
        m.restitution = eps;
        let cal = collide(m, HertzDamping::Calibrated, Some(200.0));
        let pfc = collide(m, HertzDamping::Pfc, Some(200.0));
        let cal_a1 = collide(m, HertzDamping::Calibrated, None);
        let pfc_a1 = collide(m, HertzDamping::Pfc, None);
        let pfc_ode = pfc_delivered_restitution(eps);
        println!("| {eps} | {cal:.4} | {pfc:.4} | {pfc_ode:.4} | {cal_a1:.4} | {pfc_a1:.4} |");
        assert!((cal / eps - 1.0).abs() < 0.01, "calibrated delivered {cal} for target {eps}");
        assert!((pfc / pfc_ode - 1.0).abs() < 0.01, "PFC form delivered {pfc}, continuous {pfc_ode}");
        assert!((cal_a1 / eps - 1.0).abs() < 0.05 && (pfc_a1 / pfc_ode - 1.0).abs() < 0.05);
    }
}
