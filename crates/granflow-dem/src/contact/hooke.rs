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

use super::{ContactKernel, HookeParams, PairInput, PairOutput};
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
