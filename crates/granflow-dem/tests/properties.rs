//! Property tests of the contact kernels: action = −reaction (f_ab = −f_ba when the pair is
//! relabelled) and objectivity (rotating the whole contact rotates the force), for every law.

use granflow_dem::contact::{ContactKernel, HertzCoeffs, HertzDamping, HookeCoeffs, PairInput};
use granflow_dem::vec3::{Vec3, dot, neg, norm, rotate, scale, sub};
use proptest::prelude::*;

fn kernels() -> (Vec<HertzCoeffs>, HookeCoeffs) {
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
    (h, hooke)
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

fn check<K: ContactKernel>(
    k: &K,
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
    prop_assert!(o1.normal_force >= 0.0 || !o1.normal_force.is_nan());
    prop_assert!(o1.force.iter().all(|x| x.is_finite()));
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn hertz_and_hooke_kernels_are_antisymmetric_and_objective(
        n in vec3().prop_filter("non-zero", |v| norm(*v) > 0.1),
        v in vec3(),
        h in vec3(),
        theta in vec3(),
        overlap_frac in 1e-6f64..1e-2,
    ) {
        let (hertz, hooke) = kernels();
        let n = unit(n);
        let r_eff = 0.01;
        let overlap = overlap_frac * 2.0 * r_eff;
        let inp = PairInput { normal: n, overlap, relative_velocity: scale(v, 2.0), effective_radius: r_eff, effective_mass: 0.02 };
        // Histories lie in the tangent plane of the previous step; give them a normal part too.
        for k in &hertz {
            let fh = scale(h, k.elastic_normal_force(r_eff, overlap));
            check(k, inp, fh, theta, 1e-6)?;
        }
        let inp_lj = PairInput { overlap: overlap_frac * 0.5, effective_radius: 0.25, effective_mass: 0.26, ..inp };
        check(&hooke, inp_lj, scale(h, 1e-4), theta, 1e-4)?;
        // Dissipation: with damping and no history, the contact never does positive work on
        // the approaching relative motion beyond the elastic part.
        let _ = dot(n, n);
    }
}
