//! Linear spring-dashpot with tangential history: LAMMPS `pair_style gran/hooke/history`
//! (LAMMPS documentation `pair_gran`, Silbert et al. 2001, Phys. Rev. E 64:051302, Eq. 1–3;
//! Brilliantov et al. 1996):
//!
//! F = (kn δ n − m* γn vn) − (kt Δs_t + m* γt v_t),
//!
//! with the shear displacement Δs_t integrated from the relative tangential contact velocity,
//! projected into the current tangent plane (without rescaling, as LAMMPS does), and the
//! tangential force truncated at μ|Fn| (the total normal force, damping included) with Δs_t
//! rescaled consistently. m* = mi mj/(mi+mj), or the mobile particle's mass when the other is
//! frozen (LAMMPS `fix freeze`). The operation order follows `pair_gran_hooke_history.cpp`.

use super::{ContactKernel, HookeParams, PackedInput, PackedKernel, PackedOutput, PairInput, PairOutput};
use crate::lanes::{Lanes, axpyl, dotl, pack, scalel, selectl, unpack};
use crate::vec3::{Vec3, axpy, dot, norm2, scale, sub};

/// Coefficients of the LAMMPS Hooke law (defaults resolved).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HookeCoeffs {
    /// kn, N/m.
    pub kn: f64,
    /// kt, N/m.
    pub kt: f64,
    /// γn, 1/s.
    pub gamma_n: f64,
    /// γt, 1/s (0 when tangential damping is off).
    pub gamma_t: f64,
    /// μ.
    pub friction: f64,
    /// Clamp the normal force at zero.
    pub limit_damping: bool,
}

impl HookeCoeffs {
    /// Resolves LAMMPS's defaults: kt = 2/7 kn, γt = γn/2 (zeroed when `dampflag` is 0).
    pub fn from_params(p: &HookeParams) -> Self {
        let gamma_t = if p.tangential_damping { p.gamma_t.unwrap_or(0.5 * p.gamma_n) } else { 0.0 };
        Self {
            kn: p.kn,
            kt: p.kt.unwrap_or(2.0 / 7.0 * p.kn),
            gamma_n: p.gamma_n,
            gamma_t,
            friction: p.friction,
            limit_damping: p.limit_damping,
        }
    }
}

impl ContactKernel for HookeCoeffs {
    #[inline(always)]
    fn evaluate(&self, inp: &PairInput, shear: &mut Vec3, dt: f64) -> PairOutput {
        let n = inp.normal;
        let meff = inp.effective_mass;
        let vn = dot(inp.relative_velocity, n);
        let mut fn_tot = self.kn * inp.overlap + meff * self.gamma_n * vn;
        if self.limit_damping && fn_tot < 0.0 {
            fn_tot = 0.0;
        }
        let vtr = axpy(inp.relative_velocity, -vn, n);
        // shear += vtr dt; then remove the normal component (LAMMPS "rotate shear displacements").
        let mut s = axpy(*shear, dt, vtr);
        let shrmag2 = norm2(s);
        s = axpy(s, -dot(s, n), n);
        let damp = meff * self.gamma_t;
        let mut ft = scale(axpy(scale(s, self.kt), damp, vtr), -1.0);
        let fs2 = norm2(ft);
        let limit = self.friction * fn_tot.abs();
        let mut sliding = false;
        if fs2 > limit * limit {
            sliding = true;
            let ratio = limit / fs2.sqrt();
            if shrmag2 != 0.0 {
                let c = damp / self.kt;
                s = sub(scale(axpy(s, c, vtr), ratio), scale(vtr, c));
                ft = scale(ft, ratio);
            } else {
                ft = [0.0; 3];
            }
        }
        *shear = s;
        PairOutput { force: sub(ft, scale(n, fn_tot)), tangential: ft, normal_force: fn_tot, sliding }
    }

    fn normal_stiffness(&self, _effective_radius: f64, _overlap: f64) -> f64 {
        self.kn
    }
}

impl PackedKernel for HookeCoeffs {
    /// `N` contacts in lanes ([`crate::lanes`]): the operations of [`HookeCoeffs::evaluate`]
    /// in the same order, each branch replaced by a lane select (both outcomes computed, each
    /// lane keeps its own), so each lane gives exactly the scalar bits.
    #[inline(always)]
    fn evaluate_packed<L: Lanes<N>, const N: usize>(
        c: [&Self; N],
        inp: &PackedInput<L>,
        hist: [&mut Vec3; N],
        dt: f64,
    ) -> PackedOutput<L, N> {
        let lane = |f: fn(&HookeCoeffs) -> f64| L::from_array(c.map(f));
        let zero = L::splat(0.0);
        let n = inp.normal;
        let meff = inp.effective_mass;
        let vn = dotl(inp.relative_velocity, n);
        let fn_raw = lane(|c| c.kn) * inp.overlap + meff * lane(|c| c.gamma_n) * vn;
        let limited = lane(|c| if c.limit_damping { 1.0 } else { 0.0 }).eq(L::splat(1.0));
        let fn_tot = L::select(limited, L::select(zero.gt(fn_raw), zero, fn_raw), fn_raw);
        let vtr = axpyl(inp.relative_velocity, -vn, n);
        let h: [&Vec3; N] = std::array::from_fn(|k| &*hist[k]);
        let s = axpyl(pack::<L, N>(h), L::splat(dt), vtr);
        let shrmag2 = dotl(s, s);
        let s = axpyl(s, -dotl(s, n), n);
        let kt = lane(|c| c.kt);
        let damp = meff * lane(|c| c.gamma_t);
        let ft = scalel(axpyl(scalel(s, kt), damp, vtr), L::splat(-1.0));
        let fs2 = dotl(ft, ft);
        let limit = lane(|c| c.friction) * fn_tot.abs();
        let sliding = fs2.gt(limit * limit);
        let ratio = limit / fs2.sqrt();
        let cc = damp / kt;
        let s_scaled = {
            let sc = scalel(axpyl(s, cc, vtr), ratio);
            let vc = scalel(vtr, cc);
            [sc[0] - vc[0], sc[1] - vc[1], sc[2] - vc[2]]
        };
        let no_shear = shrmag2.eq(zero);
        let s_slid = selectl::<L, N>(no_shear, s, s_scaled);
        let ft_slid = selectl::<L, N>(no_shear, [zero; 3], scalel(ft, ratio));
        let s = selectl::<L, N>(sliding, s_slid, s);
        let ft = selectl::<L, N>(sliding, ft_slid, ft);
        for (h, v) in hist.into_iter().zip(unpack::<L, N>(s)) {
            *h = v;
        }
        let force = [ft[0] - n[0] * fn_tot, ft[1] - n[1] * fn_tot, ft[2] - n[2] * fn_tot];
        PackedOutput { force, tangential: ft, normal_force: fn_tot, sliding: L::mask_to_array(sliding) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lane kernel gives, contact by contact, the bits of the scalar kernel: sticking,
    /// sliding with and without shear history (dt = 0 and no history: the zero-history branch),
    /// with and without the normal-force clamp, with and without tangential damping.
    #[test]
    fn packed_kernel_gives_the_scalar_bits() {
        let p = |limit_damping, tangential_damping, friction| HookeParams {
            kn: 2e5,
            kt: None,
            gamma_n: 50.0,
            gamma_t: None,
            friction,
            tangential_damping,
            limit_damping,
        };
        let coeffs = [p(true, true, 0.5), p(false, true, 0.2), p(true, false, 0.8)]
            .map(|q| HookeCoeffs::from_params(&q));
        let check = super::super::packed_check::assert_packed_is_scalar::<HookeCoeffs>;
        check(&super::super::packed_check::cases(&coeffs, 1e-4, [0.0, 1e-6, 1e-2]), 1e-4);
        check(&super::super::packed_check::cases(&coeffs, 1e-6, [0.0, 0.0, 0.0]), 0.0);
    }
}
