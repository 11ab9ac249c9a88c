//! Property tests of the contact kernels, for every law: action = −reaction (f_ab = −f_ba when
//! the pair is relabelled), objectivity (rotating the whole contact rotates the force), no
//! tension for the laws that clamp the normal force (Hertz-Mindlin's `notension`, Hooke with
//! `limit_damping`), and dissipation by the dashpots (their power on the relative motion is never
//! positive; a loading–unloading cycle loses exactly the dashpot work of the documented laws).
//!
//! Conventions (`contact::PairInput`, `PairOutput`): `normal` points from the centre of `a` towards
//! `b`; `force` is the force on `a`; the normal force is repulsive positive, so a force on `a`
//! without tension has dot(force, n) = −normal_force ≤ 0; v_n = dot(v_rel, n) > 0 is approach; the
//! power of the contact force on the pair (both bodies, rotation included) is dot(force, v_rel).

use granflow_dem::contact::{ContactKernel, HertzCoeffs, HertzDamping, HookeCoeffs, PairInput, PairOutput};
use granflow_dem::vec3::{Vec3, add, axpy, dot, neg, norm, rotate, scale, sub};
use proptest::prelude::*;

/// Hertz-Mindlin with PFC, calibrated and no damping (in that order; same E*, G*, μ), and the
/// LAMMPS Hooke law without and with the normal-force clamp (`limit_damping`).
fn kernels() -> (Vec<HertzCoeffs>, HookeCoeffs, HookeCoeffs) {
    let m = granflow_dem::Material::thesis_table_3_1();
    let (e, g) = granflow_dem::material::effective_moduli(&m, Some(&m), granflow_dem::Mixing::Pfc);
    let h = [HertzDamping::Pfc, HertzDamping::Calibrated, HertzDamping::None]
        .map(|d| HertzCoeffs::new(e, g, 0.6, 0.75, d).unwrap())
        .to_vec();
    let hooke = HookeCoeffs {
        kn: 2e5,
        kt: 2e5 * 2.0 / 7.0,
        gamma_n: 50.0,
        gamma_t: 25.0,
        friction: 0.5,
        limit_damping: false,
    };
    (h, hooke, HookeCoeffs { limit_damping: true, ..hooke })
}

fn unit(v: Vec3) -> Vec3 {
    scale(v, 1.0 / norm(v))
}

fn vec3() -> impl Strategy<Value = Vec3> {
    prop::array::uniform3(-1.0f64..1.0)
}

fn close(a: Vec3, b: Vec3, tol: f64) -> bool {
    norm(sub(a, b)) <= tol * (1.0 + norm(a).max(norm(b)))
}

/// The normal component of the force on `a`, repulsive positive: −dot(force, n).
fn push(o: &PairOutput, n: Vec3) -> f64 {
    -dot(o.force, n)
}

/// Round-off allowance for the normal component of the force of contact `inp`. The laws project
/// v_rel (and the history) onto the tangent plane; that leaves in the tangential force a normal
/// part of a few ε·|v_rel|/|v_t| of |F_t| (ε = 2.2e-16), and the sum F_t − F_n n rounds once more
/// (ε·|F|). The allowance, 1e-12·(|F| + |F_t|·|v_rel|/|v_t|), is ~1000 times that and far below
/// any normal force the laws produce here (a separating contact driven nearly along n, as in
/// `clamped_laws_never_pull_a_separating_contact`, needs the second term).
fn normal_tol(o: &PairOutput, inp: &PairInput) -> f64 {
    let v = inp.relative_velocity;
    let vt = norm(axpy(v, -dot(v, inp.normal), inp.normal));
    let ratio = if vt > 0.0 { norm(v) / vt } else { 1.0 };
    1e-12 * (norm(o.force) + norm(o.tangential) * ratio)
}

/// `Err` unless the output `o` of contact `inp` is free of tension: the normal force is a number
/// ≥ 0, the force on `a` has no component towards `b`, and its normal component is the reported
/// normal force.
fn no_tension(o: &PairOutput, inp: &PairInput) -> Result<(), String> {
    let p = push(o, inp.normal);
    let tol = normal_tol(o, inp);
    if o.normal_force.is_nan() || o.normal_force < 0.0 {
        return Err(format!("negative normal force {:e} N", o.normal_force));
    }
    if p < -tol {
        return Err(format!("the force on a pulls it towards b: normal component {p:e} N"));
    }
    if (p - o.normal_force).abs() > tol {
        return Err(format!("normal component {p:e} N differs from the normal force {:e} N", o.normal_force));
    }
    Ok(())
}

fn check<K: ContactKernel>(
    k: &K,
    clamped: bool,
    inp: PairInput,
    hist: Vec3,
    theta: Vec3,
    dt: f64,
) -> Result<(), TestCaseError> {
    let mut h1 = hist;
    let o1 = k.evaluate(&inp, &mut h1, dt);
    // Relabelled: b sees −n, −v_rel and the history of the opposite side (−h).
    let swapped = PairInput { normal: neg(inp.normal), relative_velocity: neg(inp.relative_velocity), ..inp };
    let mut h2 = neg(hist);
    let o2 = k.evaluate(&swapped, &mut h2, dt);
    prop_assert!(close(o1.force, neg(o2.force), 1e-12), "{:?} vs {:?}", o1.force, o2.force);
    prop_assert!(close(h1, neg(h2), 1e-12));
    prop_assert_eq!(o1.sliding, o2.sliding);
    // Objectivity: rotate n, v_rel and the history.
    let rot = PairInput {
        normal: rotate(inp.normal, theta),
        relative_velocity: rotate(inp.relative_velocity, theta),
        ..inp
    };
    let mut h3 = rotate(hist, theta);
    let o3 = k.evaluate(&rot, &mut h3, dt);
    prop_assert!(
        close(o3.force, rotate(o1.force, theta), 1e-10),
        "{:?} vs {:?}",
        o3.force,
        rotate(o1.force, theta)
    );
    prop_assert!(close(h3, rotate(h1, theta), 1e-10));
    prop_assert!(o1.force.iter().all(|x| x.is_finite()));
    for (o, i) in [(&o1, &inp), (&o2, &swapped), (&o3, &rot)] {
        // Every law: the reported normal force is the normal component of the force on a.
        prop_assert!(
            (push(o, i.normal) - o.normal_force).abs() <= normal_tol(o, i),
            "normal component {} vs normal force {}",
            push(o, i.normal),
            o.normal_force
        );
        if clamped {
            no_tension(o, i).map_err(TestCaseError::fail)?;
        }
    }
    Ok(())
}

/// Power of the dashpot on the relative motion, and its round-off allowance: with the same input,
/// history and step, F(damped) − F(undamped) is the dashpot force when the two laws share their
/// elastic parts. Round-off: each force component carries a few ulps of |F|, so the power
/// dot(F_d − F_u, v_rel) is exact to ~10 ε (|F_d| + |F_u|) |v_rel|; the allowance is 1e-14 of that
/// product (≈ 45 ε).
fn dashpot_power<K: ContactKernel>(
    damped: &K,
    undamped: &K,
    inp: &PairInput,
    hist: Vec3,
    dt: f64,
) -> (f64, f64) {
    let od = damped.evaluate(inp, &mut hist.clone(), dt);
    let ou = undamped.evaluate(inp, &mut hist.clone(), dt);
    let p = dot(sub(od.force, ou.force), inp.relative_velocity);
    (p, 1e-14 * (norm(od.force) + norm(ou.force)) * norm(inp.relative_velocity))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn hertz_and_hooke_kernels_are_antisymmetric_objective_tension_free_and_dissipative(
        n in vec3().prop_filter("non-zero", |v| norm(*v) > 0.1),
        v in vec3(),
        h in vec3(),
        theta in vec3(),
        overlap_frac in 1e-6f64..1e-2,
    ) {
        let (hertz, hooke, hooke_clamped) = kernels();
        let n = unit(n);
        let r_eff = 0.01;
        let overlap = overlap_frac * 2.0 * r_eff;
        let inp = PairInput {
            normal: n,
            overlap,
            relative_velocity: scale(v, 2.0),
            effective_radius: r_eff,
            effective_mass: 0.02,
        };
        // Histories lie in the tangent plane of the previous step; give them a normal part too.
        for k in &hertz {
            let fh = scale(h, k.elastic_normal_force(r_eff, overlap));
            check(k, true, inp, fh, theta, 1e-6)?;
        }
        let inp_lj =
            PairInput { overlap: overlap_frac * 0.5, effective_radius: 0.25, effective_mass: 0.26, ..inp };
        // The LAMMPS default (no `limit_damping`) lets the dashpot pull: no tension check there.
        check(&hooke, false, inp_lj, scale(h, 1e-4), theta, 1e-4)?;
        check(&hooke_clamped, true, inp_lj, scale(h, 1e-4), theta, 1e-4)?;

        // Dissipation. Hertz-Mindlin's elastic parts (spring, shear history, Coulomb limit on the
        // elastic normal force) do not depend on the damping form, so against HertzDamping::None
        // the force difference is the dashpot force, normal and tangential: its power must be
        // ≤ 0, and < 0 once the approach/separation speed is not negligible (then the normal
        // dashpot power is −Cn v_n², or −min(F_el, Cn|v_n|)|v_n| while the clamp acts, orders of
        // magnitude above the round-off allowance for |v_n| > 1e-3 |v_rel|).
        let vn = dot(inp.relative_velocity, n);
        for k in &hertz[..2] {
            let fh = scale(h, k.elastic_normal_force(r_eff, overlap));
            let (p, tol) = dashpot_power(k, &hertz[2], &inp, fh, 1e-6);
            prop_assert!(p <= tol, "{k:?}: the dashpot does positive work: {p:e} W (allowance {tol:e})");
            if vn.abs() > 1e-3 * norm(inp.relative_velocity) {
                prop_assert!(p < -tol, "{k:?}: no dissipation at v_n = {vn}: {p:e} W");
            }
        }
        // Hooke: the Coulomb limit uses the total normal force (damping included), so only the
        // normal parts share their elastic term; the normal dashpot power, −(F_n,d − F_n,u) v_n,
        // is −m* γn v_n² (or less in magnitude where the clamp acts), never positive.
        let hooke_undamped = HookeCoeffs { gamma_n: 0.0, gamma_t: 0.0, ..hooke };
        let vn_lj = dot(inp_lj.relative_velocity, n);
        for k in [&hooke, &hooke_clamped] {
            let od = k.evaluate(&inp_lj, &mut scale(h, 1e-4), 1e-4);
            let ou = hooke_undamped.evaluate(&inp_lj, &mut scale(h, 1e-4), 1e-4);
            let p = -(od.normal_force - ou.normal_force) * vn_lj;
            let tol = 1e-14 * (od.normal_force.abs() + ou.normal_force.abs()) * vn_lj.abs();
            prop_assert!(p <= tol, "{k:?}: the normal dashpot does positive work: {p:e} W");
            if vn_lj.abs() > 1e-3 * norm(inp_lj.relative_velocity) {
                prop_assert!(p < -tol, "{k:?}: no normal dissipation at v_n = {vn_lj}: {p:e} W");
            }
        }
    }

    /// Separating contacts fast enough that the raw sum of spring and dashpot is negative (the
    /// dashpot pulls harder than the spring pushes). The raw sum is written here from the
    /// documented laws: F_el + Cn v_n with F_el = (4/3) E* √(R* δ) δ and Cn = cn √(m* √(R* δ))
    /// (hertz.rs, thesis Eq. 3.1a, 3.3), and kn δ + m* γn v_n (LAMMPS `pair gran/hooke/history`).
    /// The clamped laws must give exactly zero normal force and no pull; the unclamped Hooke law
    /// (LAMMPS default) keeps the raw, tensile sum, and `no_tension` must reject it: the check can
    /// fail on a real kernel's output.
    #[test]
    fn clamped_laws_never_pull_a_separating_contact(
        n in vec3().prop_filter("non-zero", |v| norm(*v) > 0.1),
        t in vec3(),
        overlap_frac in 1e-6f64..1e-2,
        excess in 1.01f64..20.0,
    ) {
        let (hertz, hooke, hooke_clamped) = kernels();
        let n = unit(n);
        let tangential = axpy(t, -dot(t, n), n);
        let (r_eff, m_eff) = (0.01, 0.02);
        let overlap = overlap_frac * 2.0 * r_eff;
        for k in &hertz[..2] {
            let f_el = 4.0 / 3.0 * k.e_star * (r_eff * overlap).sqrt() * overlap;
            let c_n = k.cn * (m_eff * (r_eff * overlap).sqrt()).sqrt();
            // Raw sum = F_el (1 − excess) < 0.
            let vn = -excess * f_el / c_n;
            prop_assert!(f_el + c_n * vn < 0.0);
            let inp = PairInput {
                normal: n,
                overlap,
                relative_velocity: add(scale(n, vn), tangential),
                effective_radius: r_eff,
                effective_mass: m_eff,
            };
            let o = k.evaluate(&inp, &mut [0.0; 3], 1e-6);
            prop_assert_eq!(o.normal_force, 0.0, "{:?}: the clamp must zero the normal force", k);
            no_tension(&o, &inp).map_err(TestCaseError::fail)?;
        }
        let overlap_lj = overlap_frac * 0.5;
        let m_lj = 0.26;
        let vn = -excess * hooke.kn * overlap_lj / (m_lj * hooke.gamma_n);
        let raw = hooke.kn * overlap_lj + m_lj * hooke.gamma_n * vn;
        prop_assert!(raw < 0.0);
        let inp = PairInput {
            normal: n,
            overlap: overlap_lj,
            relative_velocity: add(scale(n, vn), tangential),
            effective_radius: 0.25,
            effective_mass: m_lj,
        };
        let o = hooke_clamped.evaluate(&inp, &mut [0.0; 3], 1e-4);
        prop_assert_eq!(o.normal_force, 0.0);
        no_tension(&o, &inp).map_err(TestCaseError::fail)?;
        let o_raw = hooke.evaluate(&inp, &mut [0.0; 3], 1e-4);
        prop_assert!(
            (o_raw.normal_force - raw).abs() <= 1e-12 * raw.abs(),
            "{} vs {raw}",
            o_raw.normal_force
        );
        prop_assert!(
            no_tension(&o_raw, &inp).is_err(),
            "tensile output {o_raw:?} passed the no-tension check"
        );
    }
}

/// A prescribed normal loading–unloading cycle: approach at speed v from δ = 0 to δ_max, then
/// separation at the same speed, no tangential motion, sampled at the midpoints δ_i of N equal
/// overlap steps Δδ. The work done on the pair is W = Σ (F_n(δ_i, −v) − F_n(δ_i, +v)) Δδ (loading:
/// dot(F, v_rel) = −F_n v over dt = Δδ/v; unloading: +F_n v), with F_n the force's normal component.
/// With the dashpot coefficient of the law, C(δ) = cn √(m* √(R* δ)) (Hertz-Mindlin, hertz.rs,
/// thesis Eq. 3.3) or m* γn (Hooke, LAMMPS `pair_gran`), the loading leg takes A = Σ C(δ_i) v Δδ
/// more than the spring alone, and the unloading leg gives back F_el − C v, or 0 where the
/// clamp acts:
///
/// * no dashpot: W = 0 (the spring returns all it took);
/// * a dashpot free to pull (Hooke, LAMMPS default): W = −2A;
/// * a clamped dashpot: W = −A − Σ min(F_el, C v) Δδ, so −2A < W < −A as soon as the clamp acts
///   on part of the unloading leg (near δ = 0 the dashpot outgrows the spring; asserted).
///
/// Tolerance: round-off only. Each of the 2N force values is exact to a few ulps, so the sums are
/// exact to ~N ε Σ|F_n|Δδ; the allowance is 1e-12 Σ (|F_n(+v)| + |F_n(−v)|) Δδ (N = 1000: ≈ 5 N ε).
#[test]
fn a_loading_unloading_cycle_dissipates_the_dashpot_work() {
    let (hertz, hooke, hooke_clamped) = kernels();
    let n = [0.0, 0.0, 1.0];
    let steps = 1000;
    let cycle = |k: &dyn Fn(&PairInput) -> PairOutput, r: f64, m: f64, delta_max: f64, v: f64| {
        let dd = delta_max / steps as f64;
        let (mut w, mut scale_sum, mut clamped_steps) = (0.0, 0.0, 0);
        for i in 0..steps {
            let delta = (i as f64 + 0.5) * dd;
            let at = |vn: f64| PairInput {
                normal: n,
                overlap: delta,
                relative_velocity: scale(n, vn),
                effective_radius: r,
                effective_mass: m,
            };
            let (load, unload) = (k(&at(v)), k(&at(-v)));
            let (fl, fu) = (push(&load, n), push(&unload, n));
            w += (fu - fl) * dd;
            scale_sum += (fl.abs() + fu.abs()) * dd;
            clamped_steps += usize::from(unload.normal_force == 0.0);
        }
        (w, 1e-12 * scale_sum, clamped_steps)
    };
    let (r, m, v) = (0.01, 0.02, 1.0);
    let dd = 1e-4 / steps as f64;
    let deltas = || (0..steps).map(|i| (i as f64 + 0.5) * dd);
    for k in &hertz {
        let (w, tol, clamped_steps) = cycle(&|p| k.evaluate(p, &mut [0.0; 3], 0.0), r, m, 1e-4, v);
        let c = |delta: f64| k.cn * (m * (r * delta).sqrt()).sqrt();
        let f_el = |delta: f64| 4.0 / 3.0 * k.e_star * (r * delta).sqrt() * delta;
        let a: f64 = deltas().map(|d| c(d) * v * dd).sum();
        let expected: f64 = -a - deltas().map(|d| f_el(d).min(c(d) * v) * dd).sum::<f64>();
        println!("{k:?}: W = {w:e} J, A = {a:e} J, clamp on {clamped_steps} of {steps} unloading steps");
        assert!((w - expected).abs() <= tol, "{k:?}: cycle work {w:e} J, dashpot law gives {expected:e} J");
        if k.cn == 0.0 {
            assert!(w.abs() <= tol, "undamped Hertz contact: cycle work {w:e} J, must be 0");
        } else {
            assert!(
                clamped_steps > 0 && clamped_steps < steps,
                "the clamp must act on part of the unloading"
            );
            assert!(w < -a - tol && w > -2.0 * a + tol, "{k:?}: W = {w:e} J outside (−2A, −A), A = {a:e} J");
        }
    }
    let (m_lj, delta_lj) = (0.26, 2e-4);
    let dd = delta_lj / steps as f64;
    let a: f64 = (0..steps).map(|_| m_lj * hooke.gamma_n * v * dd).sum();
    let (w, tol, clamped_steps) = cycle(&|p| hooke.evaluate(p, &mut [0.0; 3], 0.0), 0.25, m_lj, delta_lj, v);
    println!("Hooke: W = {w:e} J, A = {a:e} J");
    assert_eq!(clamped_steps, 0);
    assert!(
        (w + 2.0 * a).abs() <= tol,
        "unclamped Hooke: cycle work {w:e} J, dashpot law gives {:e} J",
        -2.0 * a
    );
    let (w, tol, clamped_steps) =
        cycle(&|p| hooke_clamped.evaluate(p, &mut [0.0; 3], 0.0), 0.25, m_lj, delta_lj, v);
    let expected: f64 = -a
        - (0..steps)
            .map(|i| (hooke.kn * (i as f64 + 0.5) * dd).min(m_lj * hooke.gamma_n * v) * dd)
            .sum::<f64>();
    println!("Hooke, clamped: W = {w:e} J, A = {a:e} J, clamp on {clamped_steps} of {steps} unloading steps");
    assert!(clamped_steps > 0 && clamped_steps < steps, "the clamp must act on part of the unloading");
    assert!(
        (w - expected).abs() <= tol,
        "clamped Hooke: cycle work {w:e} J, dashpot law gives {expected:e} J"
    );
    assert!(w < -a - tol && w > -2.0 * a + tol, "clamped Hooke: W = {w:e} J outside (−2A, −A), A = {a:e} J");
}

/// The dissipation check is able to fail: a Hertz-Mindlin law with its dashpot reversed (cn,
/// cs < 0, feeding energy in) gives a positive power on an approaching contact.
#[test]
fn a_reversed_dashpot_fails_the_dissipation_check() {
    let (hertz, _, _) = kernels();
    let anti = HertzCoeffs { cn: -hertz[0].cn, cs: -hertz[0].cs, ..hertz[0] };
    let n = unit([0.3, -0.2, 0.9]);
    let inp = PairInput {
        normal: n,
        overlap: 1e-5,
        relative_velocity: add(scale(n, 0.5), scale(unit([1.0, 1.0, -(0.3 - 0.2) / 0.9]), 0.1)),
        effective_radius: 0.01,
        effective_mass: 0.02,
    };
    let (p, tol) = dashpot_power(&anti, &hertz[2], &inp, [0.0; 3], 1e-6);
    assert!(p > tol, "a reversed dashpot must do positive work: {p:e} W");
    let (p, tol) = dashpot_power(&hertz[0], &hertz[2], &inp, [0.0; 3], 1e-6);
    assert!(p < -tol, "the PFC dashpot must dissipate: {p:e} W");
}
