//! f64 lanes evaluated together, for contact kernels that process two or four independent
//! contacts at once (see [`crate::contact::PackedKernel`]): [`F2`] (one SSE2 register) and
//! [`F4`] (two of them), both behind the [`Lanes`] trait a kernel is written against once.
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

        /// |self| of each lane (the sign bit cleared, as the scalar `abs`).
        #[inline(always)]
        pub(crate) fn abs(self) -> Self {
            // SAFETY: SSE2 is part of the x86_64 baseline; no memory is touched.
            unsafe { F2(_mm_andnot_pd(_mm_set1_pd(-0.0), self.0)) }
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

        /// |self| of each lane.
        #[inline(always)]
        pub(crate) fn abs(self) -> Self {
            F2([self.0[0].abs(), self.0[1].abs()])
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

use std::ops::{Add, Div, Mul, Neg, Sub};

/// `N` f64 lanes: what a kernel written once for any lane count needs. Every operation is,
/// lane by lane, the scalar IEEE operation (see the module documentation).
pub(crate) trait Lanes<const N: usize>:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self> + Neg<Output = Self>
{
    /// A lane mask.
    type Mask: Copy;
    /// The lanes of `a`.
    fn from_array(a: [f64; N]) -> Self;
    /// Every lane `a`.
    fn splat(a: f64) -> Self;
    /// The lanes.
    fn to_array(self) -> [f64; N];
    /// Square root of each lane.
    fn sqrt(self) -> Self;
    /// `max(0.0)` of each lane (NaN gives 0).
    fn max0(self) -> Self;
    /// |x| of each lane (sign bit cleared).
    fn abs(self) -> Self;
    /// self > o, lane-wise (false for NaN).
    fn gt(self, o: Self) -> Self::Mask;
    /// self == o, lane-wise.
    fn eq(self, o: Self) -> Self::Mask;
    /// Per lane: `a` where `m`, else `b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// Lane-wise or of two masks.
    fn or(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// The mask's lanes as booleans.
    fn mask_to_array(m: Self::Mask) -> [bool; N];
}

impl Lanes<2> for F2 {
    type Mask = M2;
    #[inline(always)]
    fn from_array(a: [f64; 2]) -> Self {
        F2::new(a[0], a[1])
    }
    #[inline(always)]
    fn splat(a: f64) -> Self {
        F2::splat(a)
    }
    #[inline(always)]
    fn to_array(self) -> [f64; 2] {
        self.get()
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        F2::sqrt(self)
    }
    #[inline(always)]
    fn max0(self) -> Self {
        F2::max0(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        F2::abs(self)
    }
    #[inline(always)]
    fn gt(self, o: Self) -> M2 {
        F2::gt(self, o)
    }
    #[inline(always)]
    fn eq(self, o: Self) -> M2 {
        F2::eq(self, o)
    }
    #[inline(always)]
    fn select(m: M2, a: Self, b: Self) -> Self {
        F2::select(m, a, b)
    }
    #[inline(always)]
    fn or(a: M2, b: M2) -> M2 {
        a.or(b)
    }
    #[inline(always)]
    fn mask_to_array(m: M2) -> [bool; 2] {
        m.get()
    }
}

/// Four f64 lanes as two independent pairs: each operation is issued on both pairs one
/// after the other, so two dependency chains of a kernel are interleaved instruction by
/// instruction (the out-of-order window of the CPU is too short to overlap two whole
/// contact evaluations written one after the other).
#[derive(Clone, Copy, Debug)]
pub(crate) struct F4([F2; 2]);

macro_rules! op4 {
    ($t:ident, $f:ident, $o:tt) => {
        impl $t for F4 {
            type Output = F4;
            #[inline(always)]
            fn $f(self, o: F4) -> F4 {
                F4([self.0[0] $o o.0[0], self.0[1] $o o.0[1]])
            }
        }
    };
}
op4!(Add, add, +);
op4!(Sub, sub, -);
op4!(Mul, mul, *);
op4!(Div, div, /);

impl Neg for F4 {
    type Output = F4;
    #[inline(always)]
    fn neg(self) -> F4 {
        F4([-self.0[0], -self.0[1]])
    }
}

impl Lanes<4> for F4 {
    type Mask = [M2; 2];
    #[inline(always)]
    fn from_array(a: [f64; 4]) -> Self {
        F4([F2::new(a[0], a[1]), F2::new(a[2], a[3])])
    }
    #[inline(always)]
    fn splat(a: f64) -> Self {
        F4([F2::splat(a); 2])
    }
    #[inline(always)]
    fn to_array(self) -> [f64; 4] {
        let ([a, b], [c, d]) = (self.0[0].get(), self.0[1].get());
        [a, b, c, d]
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        F4([self.0[0].sqrt(), self.0[1].sqrt()])
    }
    #[inline(always)]
    fn max0(self) -> Self {
        F4([self.0[0].max0(), self.0[1].max0()])
    }
    #[inline(always)]
    fn abs(self) -> Self {
        F4([self.0[0].abs(), self.0[1].abs()])
    }
    #[inline(always)]
    fn gt(self, o: Self) -> [M2; 2] {
        [self.0[0].gt(o.0[0]), self.0[1].gt(o.0[1])]
    }
    #[inline(always)]
    fn eq(self, o: Self) -> [M2; 2] {
        [self.0[0].eq(o.0[0]), self.0[1].eq(o.0[1])]
    }
    #[inline(always)]
    fn select(m: [M2; 2], a: Self, b: Self) -> Self {
        F4([F2::select(m[0], a.0[0], b.0[0]), F2::select(m[1], a.0[1], b.0[1])])
    }
    #[inline(always)]
    fn or(a: [M2; 2], b: [M2; 2]) -> [M2; 2] {
        [a[0].or(b[0]), a[1].or(b[1])]
    }
    #[inline(always)]
    fn mask_to_array(m: [M2; 2]) -> [bool; 4] {
        let ([a, b], [c, d]) = (m[0].get(), m[1].get());
        [a, b, c, d]
    }
}

/// A 3-vector of lanes (component-major: x of every contact, then y, then z).
pub(crate) type VL<L> = [L; 3];

/// Packs `N` 3-vectors into lanes.
#[inline(always)]
pub(crate) fn pack<L: Lanes<N>, const N: usize>(v: [&[f64; 3]; N]) -> VL<L> {
    [L::from_array(v.map(|x| x[0])), L::from_array(v.map(|x| x[1])), L::from_array(v.map(|x| x[2]))]
}

/// The `N` 3-vectors of a lane triple.
#[inline(always)]
pub(crate) fn unpack<L: Lanes<N>, const N: usize>(v: VL<L>) -> [[f64; 3]; N] {
    let [x, y, z] = v.map(L::to_array);
    std::array::from_fn(|k| [x[k], y[k], z[k]])
}

/// a · b, as the scalar `vec3::dot`: (a₀b₀ + a₁b₁) + a₂b₂.
#[inline(always)]
pub(crate) fn dotl<L: Lanes<N>, const N: usize>(a: VL<L>, b: VL<L>) -> L {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// a + s·b, as the scalar `vec3::axpy`.
#[inline(always)]
pub(crate) fn axpyl<L: Lanes<N>, const N: usize>(a: VL<L>, s: L, b: VL<L>) -> VL<L> {
    [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]]
}

/// s·a, as the scalar `vec3::scale` (a₀s, a₁s, a₂s).
#[inline(always)]
pub(crate) fn scalel<L: Lanes<N>, const N: usize>(a: VL<L>, s: L) -> VL<L> {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// a × b, as the scalar `vec3::cross`.
#[inline(always)]
pub(crate) fn cross_l<L: Lanes<N>, const N: usize>(a: VL<L>, b: VL<L>) -> VL<L> {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// Per lane: `a` where `m`, else `b`.
#[inline(always)]
pub(crate) fn selectl<L: Lanes<N>, const N: usize>(m: L::Mask, a: VL<L>, b: VL<L>) -> VL<L> {
    [L::select(m, a[0], b[0]), L::select(m, a[1], b[1]), L::select(m, a[2], b[2])]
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
                assert_eq!(fa.abs().get()[0].to_bits(), a.abs().to_bits());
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
