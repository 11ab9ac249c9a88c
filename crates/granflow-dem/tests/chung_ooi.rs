//! Chung & Ooi (2011), "Benchmark tests for verifying discrete element modelling codes at
//! particle impact level", Granular Matter 13:643–656, tests 1–8.
//!
//! Parameters: tests 1–4 as in the paper (also used by YADE's `examples/ChungOoi` scripts);
//! tests 5, 7, 8 with the materials, speeds and friction of the paper as reproduced in PySPH's
//! DEM benchmark examples. The paper's particle radius for test 5 and the set-up of test 6 were
//! not available to us: test 5 uses R = 10 mm (results are normalised and, for Hertz contacts,
//! independent of R) and test 6 uses test 5's materials and normal speed with an initial spin.
//! Expected values are independent of the engine: Hertz theory (Johnson 1985, Sec. 11.4) for
//! tests 1–2, the stated restitution for test 3, Coulomb impulse theory for gross sliding
//! (Maw, Barber & Fawcett 1976; the sliding regime has a closed form) and, in the sticking /
//! micro-slip regime, an independent planar RK4 integration of the Hertz–Mindlin equations
//! (`common::reference_wall_impact`) for tests 4–6, plus exact impulse identities for 7–8.

mod common;

use common::*;
use granflow_dem::{HertzDamping, Material, Mixing, Motion, ParticleSpec, WallMaterial};

fn sphere_mass(m: &Material, r: f64) -> f64 {
    m.density * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3)
}

/// Test 1: elastic normal impact of two identical spheres (glass, limestone), R = 10 mm,
/// ±10 m/s. Against Hertz: duration, peak overlap, peak force, rebound speed.
#[test]
fn test1_elastic_normal_impact_of_two_identical_spheres() {
    for m in [mat(4.8e10, 0.20, 2800.0, 0.35, 1.0), mat(2.0e10, 0.25, 2500.0, 0.35, 1.0)] {
        let r = 0.010;
        let mut sim = open_sim(vec![m], HertzDamping::None, Mixing::Hertz);
        let mut a = ParticleSpec::new([-r * (1.0 + 1e-6), 0.0, 0.0], r);
        a.velocity = [10.0, 0.0, 0.0];
        let mut b = ParticleSpec::new([r * (1.0 + 1e-6), 0.0, 0.0], r);
        b.velocity = [-10.0, 0.0, 0.0];
        sim.add_particle(a).unwrap();
        sim.add_particle(b).unwrap();
        let mass = sphere_mass(&m, r);
        let (tc, dmax, fmax) = hertz_impact(0.5 * mass, 0.5 * r, e_star(&m, Some(&m)), 20.0);
        sim.set_time_step(tc / 2000.0).unwrap();
        let imp = run_collision(&mut sim, 100_000);
        println!(
            "test 1 E={:e}: tc {:.4e} (Hertz {:.4e}), δmax {:.4e} ({:.4e}), Fmax {:.4e} ({:.4e})",
            m.youngs_modulus, imp.duration, tc, imp.max_overlap, dmax, imp.max_force, fmax
        );
        // Tolerances: the duration is resolved to ±1 step (0.05 %), peaks to O(Δt²).
        assert!((imp.duration / tc - 1.0).abs() < 2e-3, "duration {} vs {tc}", imp.duration);
        assert!((imp.max_overlap / dmax - 1.0).abs() < 1e-3, "overlap {} vs {dmax}", imp.max_overlap);
        assert!((imp.max_force / fmax - 1.0).abs() < 1.5e-3, "force {} vs {fmax}", imp.max_force);
        let ia = sim.index_of(1).unwrap();
        assert!((sim.particles.velocity[ia][0] + 10.0).abs() < 1e-3 * 10.0);
    }
}

/// Test 2: elastic normal impact of a sphere with a rigid plane (Al alloy, Mg alloy), R = 0.1 m,
/// 0.2 m/s.
#[test]
fn test2_elastic_normal_impact_sphere_rigid_plane() {
    for m in [mat(7.0e10, 0.33, 2699.0, 0.0, 1.0), mat(4.0e10, 0.35, 1800.0, 0.0, 1.0)] {
        let r = 0.10;
        let mut sim = sphere_wall(m, WallMaterial::Rigid, HertzDamping::None, r, 0.2, 0.0, 0.0);
        let (tc, dmax, fmax) = hertz_impact(sphere_mass(&m, r), r, e_star(&m, None), 0.2);
        sim.set_time_step(tc / 2000.0).unwrap();
        let imp = run_collision(&mut sim, 100_000);
        println!(
            "test 2 E={:e}: tc {:.4e} (Hertz {:.4e}), δmax {:.4e} ({:.4e}), Fmax {:.4e} ({:.4e})",
            m.youngs_modulus, imp.duration, tc, imp.max_overlap, dmax, imp.max_force, fmax
        );
        assert!((imp.duration / tc - 1.0).abs() < 2e-3);
        assert!((imp.max_overlap / dmax - 1.0).abs() < 1e-3);
        assert!((imp.max_force / fmax - 1.0).abs() < 1.5e-3);
        assert!((sim.particles.velocity[0][1] - 0.2).abs() < 1e-3 * 0.2);
    }
}

/// Test 3: normal impact on a rigid plane with restitution ε = 0.2 … 1 (Al oxide, cast iron;
/// R = 2.5 mm, 3.9 m/s). The calibrated damping delivers ε within 1 %; the PFC form (thesis
/// Eq. 3.3) is reported.
#[test]
fn test3_normal_restitution_sphere_rigid_plane() {
    for base in [mat(3.8e11, 0.23, 4000.0, 0.0, 1.0), mat(1.0e11, 0.25, 7000.0, 0.0, 1.0)] {
        for eps in [0.2, 0.4, 0.6, 0.8, 1.0] {
            let mut m = base;
            m.restitution = eps;
            let r = 0.0025;
            let (tc, _, _) = hertz_impact(sphere_mass(&m, r), r, e_star(&m, None), 3.9);
            let mut delivered = [0.0; 2];
            for (k, d) in [HertzDamping::Calibrated, HertzDamping::Pfc].into_iter().enumerate() {
                let mut sim = sphere_wall(m, WallMaterial::Rigid, d, r, 3.9, 0.0, 0.0);
                sim.set_time_step(tc / 2000.0).unwrap();
                run_collision(&mut sim, 200_000);
                delivered[k] = sim.particles.velocity[0][1] / 3.9;
            }
            println!(
                "test 3 E={:e} ε={eps}: calibrated {:.4}, PFC form {:.4}",
                m.youngs_modulus, delivered[0], delivered[1]
            );
            assert!(
                (delivered[0] / eps - 1.0).abs() < 0.01,
                "calibrated delivered {} for {eps}",
                delivered[0]
            );
            assert!(delivered[1] > 0.0 && delivered[1] <= 1.0 + 1e-9);
        }
    }
}

/// Test 4: oblique impact on a rigid plane at constant speed 3.9 m/s and incident angle θ
/// (Al oxide, R = 2.5 mm, μ = 0.092, ε = 0.98). Gross sliding (θ ≥ 40°): tangential
/// restitution e_t = 1 − μ(1+e_n)/tanθ and rebound spin ω = −(5/2)μ(1+e_n)v_n/R (Coulomb
/// impulse, e_n measured). All angles: angular momentum about the contact point is conserved.
/// Small angles (sticking, micro-slip): the elastic impact against the independent RK4 reference.
#[test]
fn test4_oblique_impact_constant_speed_varying_angle() {
    let m = mat(3.8e11, 0.23, 4000.0, 0.092, 0.98);
    let r = 0.0025;
    let mass = sphere_mass(&m, r);
    let (tc, _, _) = hertz_impact(mass, r, e_star(&m, None), 3.9);
    for deg in [5.0f64, 10.0, 20.0, 40.0, 50.0, 60.0, 70.0, 80.0] {
        let th = deg.to_radians();
        let (vn, vt) = (3.9 * th.cos(), 3.9 * th.sin());
        let mut sim = sphere_wall(m, WallMaterial::Rigid, HertzDamping::Calibrated, r, vn, vt, 0.0);
        sim.set_time_step(tc / 2000.0).unwrap();
        run_collision(&mut sim, 200_000);
        let v = sim.particles.velocity[0];
        let w = sim.particles.spin[0][2];
        let en = v[1] / vn;
        let et = v[0] / vt;
        let vc = v[0] + r * w;
        println!("test 4 θ={deg}°: e_n {en:.4} e_t {et:.4} ω {w:.2} rad/s, contact-point vt' {vc:.4}");
        // Angular momentum about the contact point: m R vt − I ω is conserved in every regime.
        let l0 = mass * r * vt;
        let l1 = mass * r * v[0] - 0.4 * mass * r * r * w;
        assert!((l1 / l0 - 1.0).abs() < 1e-3, "angular momentum {l1} vs {l0}");
        if deg >= 40.0 {
            let et_exp = 1.0 - m.friction * (1.0 + en) / th.tan();
            let w_exp = -2.5 * m.friction * (1.0 + en) * vn / r;
            assert!((et - et_exp).abs() < 2e-3, "e_t {et} vs {et_exp}");
            assert!((w / w_exp - 1.0).abs() < 5e-3, "ω {w} vs {w_exp}");
        }
        if deg < 40.0 {
            // Sticking / micro-slip: the same impact without normal damping against the
            // independent RK4 reference (1 % of μVn).
            let mut el = m;
            el.restitution = 1.0;
            let mut sim = sphere_wall(el, WallMaterial::Rigid, HertzDamping::None, r, vn, vt, 0.0);
            sim.set_time_step(tc / 2000.0).unwrap();
            run_collision(&mut sim, 200_000);
            let reference = reference_wall_impact(&el, r, vn, vt, 0.0, 100_000);
            let scale = m.friction * vn;
            let v = sim.particles.velocity[0];
            let w = sim.particles.spin[0][2];
            println!(
                "  elastic: e_t {:.4} (ref {:.4}), ω {:.2} (ref {:.2})",
                v[0] / vt,
                reference.vt / vt,
                w,
                reference.spin
            );
            assert!((v[0] - reference.vt).abs() < 0.01 * scale);
            assert!((r * (w - reference.spin)).abs() < 0.01 * scale);
        }
    }
}

/// Test 5: oblique impact with constant normal velocity 5 m/s and tangential velocities
/// Vt/(μVn) from 0.1 to 40 (steel E 208 GPa ν 0.3 ρ 7850; polyethylene E 1 GPa ν 0.4 ρ 1400;
/// μ = 0.3; elastic). Normalised recoil Vt'/(μVn) and spin Rω'/(μVn) against gross-sliding
/// theory (Vt'/(μVn) = ψ − 2, Rω'/(μVn) = −5 for ψ ≥ 7) and against the independent RK4 reference.
#[test]
fn test5_oblique_impact_constant_normal_velocity_varying_tangential() {
    for m in [mat(2.08e11, 0.3, 7850.0, 0.3, 1.0), mat(1.0e9, 0.4, 1400.0, 0.3, 1.0)] {
        let r = 0.01;
        let vn = 5.0;
        let (tc, _, _) = hertz_impact(sphere_mass(&m, r), r, e_star(&m, None), vn);
        for psi in [0.1, 0.5, 1.0, 2.0, 4.0, 6.0, 10.0, 20.0, 40.0] {
            let vt = psi * m.friction * vn;
            let mut sim = sphere_wall(m, WallMaterial::Rigid, HertzDamping::None, r, vn, vt, 0.0);
            sim.set_time_step(tc / 2000.0).unwrap();
            run_collision(&mut sim, 200_000);
            let v = sim.particles.velocity[0];
            let w = sim.particles.spin[0][2];
            let scale = m.friction * vn;
            let reference = reference_wall_impact(&m, r, vn, vt, 0.0, 100_000);
            println!(
                "test 5 E={:e} ψ={psi}: Vt'/μVn {:.4} (ref {:.4}), Rω'/μVn {:.4} (ref {:.4})",
                m.youngs_modulus,
                v[0] / scale,
                reference.vt / scale,
                r * w / scale,
                r * reference.spin / scale
            );
            // 1 % of μVn: the engine (Δt = tc/2000, velocity Verlet) vs RK4 at tc/10⁵.
            assert!((v[0] - reference.vt).abs() < 0.01 * scale);
            assert!((r * w - r * reference.spin).abs() < 0.01 * scale);
            if psi >= 7.0 {
                assert!((v[0] / scale - (psi - 2.0)).abs() < 0.01, "sliding recoil");
                assert!((r * w / scale + 5.0).abs() < 0.01, "sliding spin");
            }
        }
    }
}

/// Test 6: normal velocity 5 m/s, no tangential velocity, initial spin Rω0/(μVn) from −20 to 20
/// (test 5 materials). Gross sliding (|Rω0| ≥ 7μVn): Vt' = −sign(ω0)·2μVn,
/// Rω' = Rω0 − sign(ω0)·5μVn; otherwise against the RK4 reference.
#[test]
fn test6_oblique_impact_with_initial_spin() {
    for m in [mat(2.08e11, 0.3, 7850.0, 0.3, 1.0), mat(1.0e9, 0.4, 1400.0, 0.3, 1.0)] {
        let r = 0.01;
        let vn = 5.0;
        let scale = m.friction * vn;
        let (tc, _, _) = hertz_impact(sphere_mass(&m, r), r, e_star(&m, None), vn);
        for q in [-20.0, -8.0, -3.0, 1.0, 3.0, 8.0, 20.0] {
            let w0 = q * scale / r;
            let mut sim = sphere_wall(m, WallMaterial::Rigid, HertzDamping::None, r, vn, 0.0, w0);
            sim.set_time_step(tc / 2000.0).unwrap();
            run_collision(&mut sim, 200_000);
            let v = sim.particles.velocity[0];
            let w = sim.particles.spin[0][2];
            let reference = reference_wall_impact(&m, r, vn, 0.0, w0, 100_000);
            println!(
                "test 6 E={:e} Rω0/μVn={q}: Vt'/μVn {:.4} (ref {:.4}), Rω'/μVn {:.4} (ref {:.4})",
                m.youngs_modulus,
                v[0] / scale,
                reference.vt / scale,
                r * w / scale,
                r * reference.spin / scale
            );
            assert!((v[0] - reference.vt).abs() < 0.01 * scale);
            assert!((r * w - r * reference.spin).abs() < 0.01 * scale);
            if q.abs() >= 7.0 {
                let s: f64 = q.signum();
                assert!((v[0] / scale + 2.0 * s).abs() < 0.01);
                assert!((r * w / scale - (q - 5.0 * s)).abs() < 0.01);
            }
        }
    }
}

/// Coulomb impulse theory for two spheres sliding throughout (Maw et al. 1976 gross-sliding
/// limit): the change of the relative contact-point tangential velocity and of each spin.
/// Returns (Δv_a tangential, Δω_a, Δω_b) for normal impulse `jn` and initial contact slip sign.
fn sliding_impulse(mu: f64, jn: f64, ma: f64, ra: f64, rb: f64, mb: Option<f64>) -> (f64, f64, f64) {
    let jt = -mu * jn; // opposes the slip (taken positive)
    let ia = 0.4 * ma * ra * ra;
    let dwb = match mb {
        Some(mb) => rb * jt / (0.4 * mb * rb * rb),
        None => 0.0,
    };
    (jt / ma, ra * jt / ia, dwb)
}

/// Test 7: two identical spheres (Al alloy E 70 GPa ν 0.33 ρ 2700; copper E 120 GPa ν 0.35
/// ρ 8900; R = 0.1 m), ±0.2 m/s normal, both spinning with ω about z (μ = 0.4). Elastic normal
/// part to isolate the tangential law (the paper's ε = 0.5 is checked for restitution). Gross
/// sliding: Coulomb impulse theory; all cases: linear momentum and angular momentum of each
/// sphere about the contact point conserved.
#[test]
fn test7_two_identical_spheres_varying_spin() {
    for base in [mat(7.0e10, 0.33, 2700.0, 0.4, 1.0), mat(1.2e11, 0.35, 8900.0, 0.4, 1.0)] {
        let r = 0.1;
        let mass = sphere_mass(&base, r);
        let (tc, _, _) = hertz_impact(0.5 * mass, 0.5 * r, e_star(&base, Some(&base)), 0.4);
        for (eps, omega) in [(1.0, 0.5), (1.0, 2.0), (1.0, 5.0), (1.0, 12.0), (1.0, 22.0), (0.5, 2.0)] {
            let mut m = base;
            m.restitution = eps;
            let damping = if eps < 1.0 { HertzDamping::Calibrated } else { HertzDamping::None };
            let mut sim = open_sim(vec![m], damping, Mixing::Hertz);
            let mut a = ParticleSpec::new([-r * (1.0 + 1e-6), 0.0, 0.0], r);
            a.velocity = [0.2, 0.0, 0.0];
            a.spin = [0.0, 0.0, omega];
            let mut b = ParticleSpec::new([r * (1.0 + 1e-6), 0.0, 0.0], r);
            b.velocity = [-0.2, 0.0, 0.0];
            b.spin = [0.0, 0.0, omega];
            sim.add_particle(a).unwrap();
            sim.add_particle(b).unwrap();
            sim.set_time_step(tc / 2000.0).unwrap();
            run_collision(&mut sim, 200_000);
            let (ia, ib) = (sim.index_of(1).unwrap(), sim.index_of(2).unwrap());
            let (va, vb) = (sim.particles.velocity[ia], sim.particles.velocity[ib]);
            let (wa, wb) = (sim.particles.spin[ia][2], sim.particles.spin[ib][2]);
            println!(
                "test 7 E={:e} ε={eps} ω={omega}: va' ({:.4},{:.4}) ωa' {:.4} ωb' {:.4}",
                m.youngs_modulus, va[0], va[1], wa, wb
            );
            let en = (vb[0] - va[0]) / 0.4;
            if eps < 1.0 {
                assert!((en / eps - 1.0).abs() < 0.01, "restitution {en}");
                continue;
            }
            // Momentum.
            assert!((va[1] + vb[1]).abs() < 1e-9 && (va[0] + vb[0]).abs() < 1e-9);
            // Angular momentum of a about the contact point (+x side): m R vy ... L = I ω − m R v_y.
            let la0 = 0.4 * mass * r * r * omega;
            let la1 = 0.4 * mass * r * r * wa - mass * r * va[1];
            assert!((la1 - la0).abs() < 1e-3 * la0.abs().max(mass * r * 0.2));
            // Contact slip: a's contact point moves with +Rω ŷ... relative slip 2Rω ŷ; sliding
            // throughout iff 2Rω ≥ 7 μ (1+e) m* v / m·2 (Δ slip per unit impulse = 7/m).
            let jn = 0.5 * mass * (1.0 + en) * 0.4;
            let slip = 2.0 * r * omega;
            if slip > 7.0 * m.friction * jn / mass * 1.05 {
                let (dva, dwa, _) = sliding_impulse(m.friction, jn, mass, r, r, Some(mass));
                // a's tangential impulse is along −ŷ (its contact point slides +ŷ relative to b).
                assert!((va[1] - dva).abs() < 0.01 * dva.abs(), "sliding va_y {} vs {dva}", va[1]);
                assert!(((wa - omega) - dwa).abs() < 0.01 * dwa.abs(), "sliding Δωa {} vs {dwa}", wa - omega);
                assert!((wb - wa).abs() < 1e-6 * omega.abs());
            }
        }
    }
}

/// Test 8: a sphere (R = 0.1 m; Al alloy; nylon E 2.5 GPa ν 0.4 ρ 1000) striking a much larger
/// immovable sphere (R = 0.5 m, a fixed group) with normal velocity 0.2 m/s and tangential
/// velocity Vt (μ = 0.4; elastic for the tangential checks). Gross sliding: Coulomb impulse
/// theory; all cases: angular momentum about the contact point conserved.
#[test]
fn test8_two_differently_sized_spheres_varying_tangential_velocity() {
    for m in [mat(7.0e10, 0.33, 2700.0, 0.4, 1.0), mat(2.5e9, 0.4, 1000.0, 0.4, 1.0)] {
        let (ra, rb) = (0.1, 0.5);
        let mass = sphere_mass(&m, ra);
        let rstar = ra * rb / (ra + rb);
        let (tc, _, _) = hertz_impact(mass, rstar, e_star(&m, Some(&m)), 0.2);
        for vt in [0.01, 0.05, 0.2, 0.5, 1.0, 1.6] {
            let mut sim = open_sim(vec![m], HertzDamping::None, Mixing::Hertz);
            let fixed = sim.add_group("big", Motion::Prescribed, [rb, 0.0, 0.0]);
            let mut a = ParticleSpec::new([-ra * (1.0 + 1e-6), 0.0, 0.0], ra);
            a.velocity = [0.2, vt, 0.0];
            let mut b = ParticleSpec::new([rb, 0.0, 0.0], rb);
            b.group = fixed;
            sim.add_particle(a).unwrap();
            sim.add_particle(b).unwrap();
            sim.set_time_step(tc / 2000.0).unwrap();
            run_collision(&mut sim, 200_000);
            let ia = sim.index_of(1).unwrap();
            let va = sim.particles.velocity[ia];
            let wa = sim.particles.spin[ia][2];
            println!(
                "test 8 E={:e} Vt={vt}: va' ({:.4},{:.4}) ωa' {:.4}",
                m.youngs_modulus, va[0], va[1], wa
            );
            // Angular momentum of a about the contact point (+x side): L = I ωz − m R vy.
            let l0 = -mass * ra * vt;
            let l1 = 0.4 * mass * ra * ra * wa - mass * ra * va[1];
            assert!((l1 - l0).abs() < 1e-3 * l0.abs());
            let en = -va[0] / 0.2;
            let jn = mass * (1.0 + en) * 0.2;
            // Slip changes by 3.5/m per unit tangential impulse (fixed partner).
            if vt > 3.5 * m.friction * jn / mass * 1.05 {
                let (dva, dwa, _) = sliding_impulse(m.friction, jn, mass, ra, rb, None);
                assert!(((va[1] - vt) - dva).abs() < 0.01 * dva.abs(), "sliding Δvy {} vs {dva}", va[1] - vt);
                // The contact point is on +x: torque z = R ex × Ft ŷ = R Ft, Ft = jt < 0 here.
                assert!((wa - dwa).abs() < 0.01 * dwa.abs(), "sliding ω {wa} vs {dwa}");
            }
        }
    }
}
