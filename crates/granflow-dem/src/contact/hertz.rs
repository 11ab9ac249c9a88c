//! Hertz-Mindlin contact in the PFC3D form (thesis Sec. 3.1, Eq. 3.1–3.3; PFC3D User's Manual 2008).
//!
//! * Normal (Eq. 3.1a, 3.2a): Fn = Kⁿ Uⁿ with the secant stiffness
//!   Kⁿ = 2⟨G⟩√(2R̃)/(3(1−⟨ν⟩)) · √Uⁿ, R̃ = 2RaRb/(Ra+Rb). Written with E* = ⟨G⟩/(1−⟨ν⟩) and
//!   R* = R̃/2 this is the Hertz law Fn = (4/3)E*√R* δ^{3/2} (Johnson 1985, Eq. 4.23).
//! * Tangential (Eq. 3.1b, 3.2a): ΔFs = −kˢ ΔUs with the tangent stiffness
//!   kˢ = 2(⟨G⟩² 3(1−⟨ν⟩) R̃)^{1/3}/(2−⟨ν⟩) · |Fn|^{1/3}, which equals Mindlin's 8G*a with the
//!   Hertz contact radius a = √(R*δ) and G* = ⟨G⟩/(2(2−⟨ν⟩)); the kernel uses that identity
//!   (one square root instead of a cube root). The accumulated shear force is rotated into
//!   the current tangent plane every step (its magnitude kept) and capped at μs|Fn| (Coulomb).
//! * Damping (Eq. 3.3): Dᵢ = Cᵢ|u_rᵢ| against the motion, Cᵢ = 2β√(m kᵢ), β = |ln ε|/√(π²+ln²ε)
//!   (App. A.1 `damcoef`), kᵢ the tangent stiffness (normal: dFn/dδ = 2E*√(R*δ); shear: kˢ);
//!   the shear part is dropped while the contact slides and the total normal force is never
//!   attractive (`damp viscous notension`). The calibrated alternative ([`HertzDamping::Calibrated`])
//!   uses Cᵢ = α√(m kᵢ) with the secant normal stiffness Kⁿ (Tsuji et al. 1992, Powder Technol.
//!   71:239, Eq. 11 form ∝ δ^{1/4}) and α found from ε by [`super::calibration`], so that a binary
//!   collision delivers ε exactly (docs/thesis-conventions.md, "Damping of Eq. 3.3b with Hertz
//!   contacts").

use serde::{Deserialize, Serialize};

use super::{ContactKernel, PackedInput, PackedKernel, PackedOutput, PairInput, PairOutput, calibration};
use crate::error::{DemError, check_range};
use crate::lanes::{Lanes, axpyl, dotl, pack, scalel, selectl, unpack};
use crate::vec3::{Vec3, axpy, dot, norm2, scale, sub};

/// Which damping accompanies the Hertz-Mindlin springs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum HertzDamping {
    /// PFC3D viscous damping of thesis Eq. 3.3 (β from ε as if the spring were linear): what
    /// the thesis ran; the delivered restitution differs from ε.
    #[default]
    Pfc,
    /// Damping ∝ δ^{1/4} calibrated once so that a binary Hertz collision delivers ε.
    Calibrated,
    /// No damping (elastic contacts).
    None,
}

/// Smallest restitution the calibrated damping accepts. Below it the collision is nearly
/// critically overdamped: the calibration's dimensionless collision (see [`calibration`]) lasts
/// ever longer (ε = 10⁻³ already takes seconds to invert, 10⁻⁶ and below never finishes), and
/// no granular material rebounds this little (dry grains: ε ≳ 0.1). Use `damping = "pfc"`,
/// which has a closed form, for smaller values.
pub const MIN_CALIBRATED_RESTITUTION: f64 = 0.01;
/// Refuses a restitution below [`MIN_CALIBRATED_RESTITUTION`] for the calibrated damping
/// (naming `field`).
pub fn check_calibrated_restitution(field: &str, restitution: f64) -> Result<(), DemError> {
    if restitution.is_finite() && restitution < MIN_CALIBRATED_RESTITUTION {
        return Err(DemError::OutOfRange {
            field: field.to_string(),
            value: restitution,
            expected: format!(
                "[{MIN_CALIBRATED_RESTITUTION}, 1] with damping = \"calibrated\" (a nearly fully \
                 overdamped collision takes too long to calibrate and is no granular contact; \
                 use damping = \"pfc\" for smaller values)"
            ),
        });
    }
    Ok(())
}

/// Mixed coefficients of one Hertz-Mindlin species pair.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HertzCoeffs {
    /// Effective Young's modulus E* (Pa).
    pub e_star: f64,
    /// Effective shear modulus G* (Pa).
    pub g_star: f64,
    /// Friction coefficient μs.
    pub friction: f64,
    /// Normal damping factor: Cn = `cn`·√(m* s), s = √(R*δ).
    pub cn: f64,
    /// Shear damping factor: Cs = `cs`·√(m* s).
    pub cs: f64,
}

/// β = |ln ε|/√(π² + ln²ε) (thesis Eq. 3.3b; App. A.1 `damcoef`).
pub fn pfc_damping_ratio(restitution: f64) -> f64 {
    let l = restitution.ln();
    l.abs() / (std::f64::consts::PI.powi(2) + l * l).sqrt()
}

impl HertzCoeffs {
    /// Coefficients from the effective moduli, the friction, the restitution and the damping form.
    pub fn new(
        e_star: f64,
        g_star: f64,
        friction: f64,
        restitution: f64,
        damping: HertzDamping,
    ) -> Result<Self, DemError> {
        check_range("contact.effective_youngs_modulus", e_star, 0.0, f64::INFINITY, true, true)?;
        check_range("contact.effective_shear_modulus", g_star, 0.0, f64::INFINITY, true, true)?;
        check_range("material.restitution", restitution, 0.0, 1.0, true, false)?;
        let (cn, cs) = match damping {
            HertzDamping::None => (0.0, 0.0),
            HertzDamping::Pfc => {
                let beta = pfc_damping_ratio(restitution);
                // Tangent stiffnesses: dFn/dδ = 2E*s, kˢ = 8G*s.
                (2.0 * beta * (2.0 * e_star).sqrt(), 2.0 * beta * (8.0 * g_star).sqrt())
            }
            HertzDamping::Calibrated => {
                check_calibrated_restitution("material.restitution", restitution)?;
                let alpha = calibration::tsuji_alpha(restitution);
                // Secant normal stiffness Kⁿ = (4/3)E*s; shear tangent stiffness 8G*s.
                (alpha * (4.0 / 3.0 * e_star).sqrt(), alpha * (8.0 * g_star).sqrt())
            }
        };
        Ok(Self { e_star, g_star, friction, cn, cs })
    }

    /// Hertz normal force (4/3)E*√R* δ^{3/2} (thesis Eq. 3.1a with 3.2a), N.
    pub fn elastic_normal_force(&self, effective_radius: f64, overlap: f64) -> f64 {
        4.0 / 3.0 * self.e_star * (effective_radius * overlap).sqrt() * overlap
    }
}

impl PackedKernel for HertzCoeffs {
    /// `N` contacts in lanes ([`crate::lanes`]): the operations of [`HertzCoeffs::evaluate`]
    /// in the same order, each branch replaced by a lane select, so each lane gives exactly
    /// the scalar bits; the dependency chains of the contacts (three or four square roots and
    /// two divisions deep) run side by side with no branch to mispredict.
    #[inline(always)]
    fn evaluate_packed<L: Lanes<N>, const N: usize>(
        c: [&Self; N],
        inp: &PackedInput<L>,
        hist: [&mut Vec3; N],
        dt: f64,
    ) -> PackedOutput<L, N> {
        let lane = |f: fn(&HertzCoeffs) -> f64| L::from_array(c.map(f));
        let zero = L::splat(0.0);
        let n = inp.normal;
        let delta = inp.overlap;
        let s = (inp.effective_radius * delta).sqrt();
        let fn_el = L::splat(4.0 / 3.0) * lane(|c| c.e_star) * s * delta;
        let vr = inp.relative_velocity;
        let vn = dotl(vr, n);
        let vt = axpyl(vr, -vn, n);
        let cn = lane(|c| c.cn);
        let sqrt_ms = L::select(cn.eq(zero), zero, (inp.effective_mass * s).sqrt());
        let fn_tot = (fn_el + cn * sqrt_ms * vn).max0();
        // Rotation of the history into the tangent plane (both outcomes of each test, selected).
        let h: [&Vec3; N] = std::array::from_fn(|k| &*hist[k]);
        let fs0 = pack::<L, N>(h);
        let old2 = dotl(fs0, fs0);
        let rot = axpyl(fs0, -dotl(fs0, n), n);
        let new2 = dotl(rot, rot);
        let rescaled = scalel(rot, (old2 / new2).sqrt());
        let fs = selectl::<L, N>(old2.gt(zero), selectl::<L, N>(new2.gt(zero), rescaled, rot), fs0);
        let ks = L::splat(8.0) * lane(|c| c.g_star) * s;
        let fs = axpyl(fs, -ks * L::splat(dt), vt);
        let limit = lane(|c| c.friction) * fn_el;
        let fs2 = dotl(fs, fs);
        let sliding = fs2.gt(limit * limit);
        let fs = selectl::<L, N>(sliding, scalel(fs, limit / fs2.sqrt()), fs);
        let cs = lane(|c| c.cs);
        let ft = selectl::<L, N>(L::or(sliding, cs.eq(zero)), fs, axpyl(fs, -cs * sqrt_ms, vt));
        let force = [ft[0] - n[0] * fn_tot, ft[1] - n[1] * fn_tot, ft[2] - n[2] * fn_tot];
        for (h, v) in hist.into_iter().zip(unpack::<L, N>(fs)) {
            *h = v;
        }
        PackedOutput { force, tangential: ft, normal_force: fn_tot, sliding: L::mask_to_array(sliding) }
    }
}

impl ContactKernel for HertzCoeffs {
    #[inline(always)]
    fn evaluate(&self, inp: &PairInput, hist: &mut Vec3, dt: f64) -> PairOutput {
        let n = inp.normal;
        let delta = inp.overlap;
        debug_assert!(delta > 0.0);
        // Hertz contact radius a = √(R*δ).
        let s = (inp.effective_radius * delta).sqrt();
        let fn_el = 4.0 / 3.0 * self.e_star * s * delta;
        let vn = dot(inp.relative_velocity, n); // > 0 approaching
        let vt = axpy(inp.relative_velocity, -vn, n);
        let sqrt_ms = if self.cn != 0.0 { (inp.effective_mass * s).sqrt() } else { 0.0 };
        // Normal: elastic + viscous, never attractive (`notension`).
        let fn_tot = (fn_el + self.cn * sqrt_ms * vn).max(0.0);
        // Shear force history: rotate into the current tangent plane keeping its magnitude.
        let mut fs = *hist;
        let old2 = norm2(fs);
        if old2 > 0.0 {
            fs = axpy(fs, -dot(fs, n), n);
            let new2 = norm2(fs);
            if new2 > 0.0 {
                fs = scale(fs, (old2 / new2).sqrt());
            }
        }
        // Incremental shear force with the tangent stiffness kˢ = 8G*a.
        let ks = 8.0 * self.g_star * s;
        fs = axpy(fs, -ks * dt, vt);
        // Coulomb limit on the elastic normal force.
        let limit = self.friction * fn_el;
        let fs2 = norm2(fs);
        let sliding = fs2 > limit * limit;
        if sliding {
            fs = scale(fs, limit / fs2.sqrt());
        }
        *hist = fs;
        // Shear damping only while sticking.
        let ft = if sliding || self.cs == 0.0 { fs } else { axpy(fs, -self.cs * sqrt_ms, vt) };
        PairOutput { force: sub(ft, scale(n, fn_tot)), tangential: ft, normal_force: fn_tot, sliding }
    }

    fn normal_stiffness(&self, effective_radius: f64, overlap: f64) -> f64 {
        2.0 * self.e_star * (effective_radius * overlap).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pfc_coefficients_match_thesis_eq_3_2a() {
        // Equal spheres R = 0.02 m of the Table 3.1 material: Kⁿ from Eq. 3.2a directly.
        let m = crate::material::Material::thesis_table_3_1();
        let (e, g) = crate::material::effective_moduli(&m, Some(&m), crate::material::Mixing::Pfc);
        let c = HertzCoeffs::new(e, g, 0.6, 0.75, HertzDamping::Pfc).unwrap();
        let (r, delta): (f64, f64) = (0.02, 1e-5);
        let gm = m.shear_modulus();
        let nu = m.poisson_ratio;
        let r_tilde = r; // 2R·R/(2R)
        let kn = 2.0 * gm * (2.0 * r_tilde).sqrt() / (3.0 * (1.0 - nu)) * delta.sqrt();
        let f = c.elastic_normal_force(r_tilde / 2.0, delta);
        assert!((f / (kn * delta) - 1.0).abs() < 1e-13);
        // kˢ of Eq. 3.2a from |Fn|^{1/3} against 8G*a.
        let ks_pfc = 2.0 * (gm * gm * 3.0 * (1.0 - nu) * r_tilde).cbrt() / (2.0 - nu) * f.cbrt();
        let ks = 8.0 * c.g_star * (r_tilde / 2.0 * delta).sqrt();
        assert!((ks / ks_pfc - 1.0).abs() < 1e-12, "{ks} {ks_pfc}");
    }

    /// The lane kernels give, contact by contact, the bits of the scalar kernel: sticking,
    /// sliding, fresh and rotated histories, undamped and damped coefficients.
    #[test]
    fn packed_kernels_give_the_scalar_bits() {
        let m = crate::material::Material::thesis_table_3_1();
        let (e, g) = crate::material::effective_moduli(&m, Some(&m), crate::material::Mixing::Pfc);
        let coeffs = [
            HertzCoeffs::new(e, g, 0.6, 0.75, HertzDamping::Pfc).unwrap(),
            HertzCoeffs::new(e, g, 0.3, 0.5, HertzDamping::Calibrated).unwrap(),
            HertzCoeffs::new(e, g, 0.6, 0.9, HertzDamping::None).unwrap(),
        ];
        let cases = super::super::packed_check::cases(&coeffs, 1e-5, [0.0, 1e-3, 10.0]);
        super::super::packed_check::assert_packed_is_scalar(&cases, 1e-5);
    }

    #[test]
    fn damping_ratio_of_app_a1() {
        let b = pfc_damping_ratio(0.75);
        assert!((b - 0.0911).abs() < 1e-4, "{b}");
        assert_eq!(pfc_damping_ratio(1.0), 0.0);
    }
}
