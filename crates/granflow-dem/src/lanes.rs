//! Two f64 lanes evaluated together, for contact kernels that process two independent contacts
//! at once (see [`crate::contact::ContactKernel::evaluate2`]).
//!
//! Every operation is the IEEE operation of the scalar code applied to each lane (add, sub,
//! mul, div, sqrt are correctly rounded in both forms; negation flips the sign bit), so a
//! kernel written on [`F2`] gives, lane by lane, exactly the bits of its scalar form. Branches
//! of the scalar form become [`F2::select`]: both sides are computed and each lane keeps the
//! one its condition picks (a discarded side may hold an infinity or a NaN; it never reaches
//! a result). On x86_64 the lanes are one SSE2 register (the baseline of that target), so a
//! square root or a division of two contacts costs one instruction and the two dependency
//! chains run side by side; elsewhere they are a plain pair.
//!
//! Written by hand rather than taken from a SIMD crate (`wide::f64x2` would serve): the kernel
//! needs only these few operations, and each is pinned here to the exact scalar IEEE operation,
//! which the bit-identity with the scalar kernels (tested below) depends on.

#[cfg(target_arch = "x86_64")]
mod imp {
    use std::arch::x86_64::*;

    /// Two f64 lanes.
    #[derive(Clone, Copy, Debug)]
    pub(crate) struct F2(__m128d);

    /// A lane mask (all bits set where true).
    #[derive(Clone, Copy, Debug)]
    pub(crate) struct M2(__m128d);

    impl F2 {
        /// Lanes (a, b).
        #[inline(always)]
        pub(crate) fn new(a: f64, b: f64) -> Self {
            // SAFETY: SSE2 is part of the x86_64 baseline; no memory is touched.
            unsafe { F2(_mm_set_pd(b, a)) }
        }

        /// Both lanes `a`.
        #[inline(always)]
        pub(crate) fn splat(a: f64) -> Self {
            // SAFETY: SSE2 is part of the x86_64 baseline; no memory is touched.
            unsafe { F2(_mm_set1_pd(a)) }
        }

        /// The lanes.
        #[inline(always)]
        pub(crate) fn get(self) -> [f64; 2] {
            // SAFETY: SSE2 is part of the x86_64 baseline; no memory is touched.
            unsafe { [_mm_cvtsd_f64(self.0), _mm_cvtsd_f64(_mm_unpackhi_pd(self.0, self.0))] }
        }

        /// Square root of each lane.
        #[inline(always)]
        pub(crate) fn sqrt(self) -> Self {
            // SAFETY: SSE2 is part of the x86_64 baseline; no memory is touched.
            unsafe { F2(_mm_sqrt_pd(self.0)) }
        }

        /// `self.max(0.0)` of the scalar code for every non-NaN lane and for NaN (which gives
        /// 0): `maxpd` returns its second operand when either is NaN or both are zeros.
        #[inline(always)]
        pub(crate) fn max0(self) -> Self {
            // SAFETY: SSE2 is part of the x86_64 baseline; no memory is touched.
            unsafe { F2(_mm_max_pd(self.0, _mm_setzero_pd())) }
        }

        /// self > o, lane-wise (false for NaN, as the scalar `>`).
        #[inline(always)]
        pub(crate) fn gt(self, o: Self) -> M2 {
            // SAFETY: SSE2 is part of the x86_64 baseline; no memory is touched.
            unsafe { M2(_mm_cmpgt_pd(self.0, o.0)) }
        }

        /// self == o, lane-wise.
        #[inline(always)]
        pub(crate) fn eq(self, o: Self) -> M2 {
            // SAFETY: SSE2 is part of the x86_64 baseline; no memory is touched.
            unsafe { M2(_mm_cmpeq_pd(self.0, o.0)) }
        }

        /// Per lane: `a` where `m`, else `b`.
        #[inline(always)]
        pub(crate) fn select(m: M2, a: Self, b: Self) -> Self {
            // SAFETY: SSE2 is part of the x86_64 baseline; no memory is touched.
            unsafe { F2(_mm_or_pd(_mm_and_pd(m.0, a.0), _mm_andnot_pd(m.0, b.0))) }
        }
    }

    impl M2 {
        /// Lane-wise or.
        #[inline(always)]
        pub(crate) fn or(self, o: Self) -> Self {
            // SAFETY: SSE2 is part of the x86_64 baseline; no memory is touched.
            unsafe { M2(_mm_or_pd(self.0, o.0)) }
        }

        /// The lanes as booleans.
        #[inline(always)]
        pub(crate) fn get(self) -> [bool; 2] {
            // SAFETY: SSE2 is part of the x86_64 baseline; no memory is touched.
            let m = unsafe { _mm_movemask_pd(self.0) };
            [m & 1 != 0, m & 2 != 0]
        }
    }

    impl std::ops::Add for F2 {
        type Output = F2;
        #[inline(always)]
        fn add(self, o: F2) -> F2 {
            // SAFETY: SSE2 is part of the x86_64 baseline; no memory is touched.
            unsafe { F2(_mm_add_pd(self.0, o.0)) }
        }
    }

    impl std::ops::Sub for F2 {
        type Output = F2;
        #[inline(always)]
        fn sub(self, o: F2) -> F2 {
            // SAFETY: SSE2 is part of the x86_64 baseline; no memory is touched.
            unsafe { F2(_mm_sub_pd(self.0, o.0)) }
        }
    }

    impl std::ops::Mul for F2 {
        type Output = F2;
        #[inline(always)]
        fn mul(self, o: F2) -> F2 {
            // SAFETY: SSE2 is part of the x86_64 baseline; no memory is touched.
            unsafe { F2(_mm_mul_pd(self.0, o.0)) }
        }
    }

    impl std::ops::Div for F2 {
        type Output = F2;
        #[inline(always)]
        fn div(self, o: F2) -> F2 {
            // SAFETY: SSE2 is part of the x86_64 baseline; no memory is touched.
            unsafe { F2(_mm_div_pd(self.0, o.0)) }
        }
    }

    impl std::ops::Neg for F2 {
        type Output = F2;
        #[inline(always)]
        fn neg(self) -> F2 {
            // The sign bit flipped, as the scalar negation.
            // SAFETY: SSE2 is part of the x86_64 baseline; no memory is touched.
            unsafe { F2(_mm_xor_pd(self.0, _mm_set1_pd(-0.0))) }
        }
    }
}

#[cfg(not(target_arch = "x86_64"))]
mod imp {
    /// Two f64 lanes.
    #[derive(Clone, Copy, Debug)]
    pub(crate) struct F2([f64; 2]);

    /// A lane mask.
    #[derive(Clone, Copy, Debug)]
    pub(crate) struct M2([bool; 2]);

    impl F2 {
        /// Lanes (a, b).
        #[inline(always)]
        pub(crate) fn new(a: f64, b: f64) -> Self {
            F2([a, b])
        }

        /// Both lanes `a`.
        #[inline(always)]
        pub(crate) fn splat(a: f64) -> Self {
            F2([a, a])
        }

        /// The lanes.
        #[inline(always)]
        pub(crate) fn get(self) -> [f64; 2] {
            self.0
        }

        /// Square root of each lane.
        #[inline(always)]
        pub(crate) fn sqrt(self) -> Self {
            F2([self.0[0].sqrt(), self.0[1].sqrt()])
        }

        /// `self.max(0.0)` of the scalar code.
        #[inline(always)]
        pub(crate) fn max0(self) -> Self {
            F2([self.0[0].max(0.0), self.0[1].max(0.0)])
        }

        /// self > o, lane-wise.
        #[inline(always)]
        pub(crate) fn gt(self, o: Self) -> M2 {
            M2([self.0[0] > o.0[0], self.0[1] > o.0[1]])
        }

        /// self == o, lane-wise.
        #[inline(always)]
        pub(crate) fn eq(self, o: Self) -> M2 {
            M2([self.0[0] == o.0[0], self.0[1] == o.0[1]])
        }

        /// Per lane: `a` where `m`, else `b`.
        #[inline(always)]
        pub(crate) fn select(m: M2, a: Self, b: Self) -> Self {
            F2([if m.0[0] { a.0[0] } else { b.0[0] }, if m.0[1] { a.0[1] } else { b.0[1] }])
        }
    }

    impl M2 {
        /// Lane-wise or.
        #[inline(always)]
        pub(crate) fn or(self, o: Self) -> Self {
            M2([self.0[0] | o.0[0], self.0[1] | o.0[1]])
        }

        /// The lanes as booleans.
        #[inline(always)]
        pub(crate) fn get(self) -> [bool; 2] {
            self.0
        }
    }

    macro_rules! op {
        ($t:ident, $f:ident, $o:tt) => {
            impl std::ops::$t for F2 {
                type Output = F2;
                #[inline(always)]
                fn $f(self, o: F2) -> F2 {
                    F2([self.0[0] $o o.0[0], self.0[1] $o o.0[1]])
                }
            }
        };
    }
    op!(Add, add, +);
    op!(Sub, sub, -);
    op!(Mul, mul, *);
    op!(Div, div, /);

    impl std::ops::Neg for F2 {
        type Output = F2;
        #[inline(always)]
        fn neg(self) -> F2 {
            F2([-self.0[0], -self.0[1]])
        }
    }
}

pub(crate) use imp::{F2, M2};

/// A 3-vector of lane pairs (component-major: x of both contacts, then y, then z).
pub(crate) type V2 = [F2; 3];

/// Packs two 3-vectors into lanes.
#[inline(always)]
pub(crate) fn v2(a: &[f64; 3], b: &[f64; 3]) -> V2 {
    [F2::new(a[0], b[0]), F2::new(a[1], b[1]), F2::new(a[2], b[2])]
}

/// The two 3-vectors of a lane triple.
#[inline(always)]
pub(crate) fn unv2(v: V2) -> [[f64; 3]; 2] {
    let [x, y, z] = v.map(F2::get);
    [[x[0], y[0], z[0]], [x[1], y[1], z[1]]]
}

/// a · b, as the scalar `vec3::dot`: (a₀b₀ + a₁b₁) + a₂b₂.
#[inline(always)]
pub(crate) fn dot2(a: V2, b: V2) -> F2 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// a + s·b, as the scalar `vec3::axpy`.
#[inline(always)]
pub(crate) fn axpy2(a: V2, s: F2, b: V2) -> V2 {
    [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]]
}

/// s·a, as the scalar `vec3::scale` (a₀s, a₁s, a₂s).
#[inline(always)]
pub(crate) fn scale2(a: V2, s: F2) -> V2 {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// Per lane: `a` where `m`, else `b`.
#[inline(always)]
pub(crate) fn select2(m: M2, a: V2, b: V2) -> V2 {
    [F2::select(m, a[0], b[0]), F2::select(m, a[1], b[1]), F2::select(m, a[2], b[2])]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lanes_give_the_scalar_bits() {
        let xs = [1.0f64, -2.5, 3.0e-300, 7.0 / 3.0, -0.0, 1e300];
        for &a in &xs {
            for &b in &xs {
                let (fa, fb) = (F2::new(a, b), F2::new(b, a));
                assert_eq!((fa + fb).get()[0].to_bits(), (a + b).to_bits());
                assert_eq!((fa - fb).get()[1].to_bits(), (b - a).to_bits());
                assert_eq!((fa * fb).get()[0].to_bits(), (a * b).to_bits());
                assert_eq!((fa / fb).get()[1].to_bits(), (b / a).to_bits());
                assert_eq!((-fa).get()[1].to_bits(), (-b).to_bits());
                assert_eq!(fa.abs_sqrt_bits(), [a.abs().sqrt().to_bits(), b.abs().sqrt().to_bits()]);
                if a != 0.0 {
                    // (The sign of max(±0, 0) is left open by f64::max; kernels never meet −0.)
                    assert_eq!(fa.max0().get()[0].to_bits(), a.max(0.0).to_bits(), "{a}");
                }
                assert_eq!(fa.gt(fb).get(), [a > b, b > a]);
                let s = F2::select(fa.gt(fb), fa, fb).get();
                assert_eq!(s[0].to_bits(), if a > b { a } else { b }.to_bits());
            }
        }
    }

    impl F2 {
        fn abs_sqrt_bits(self) -> [u64; 2] {
            let [a, b] = self.get();
            F2::new(a.abs(), b.abs()).sqrt().get().map(f64::to_bits)
        }
    }
}
