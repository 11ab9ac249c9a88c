//! Statistics of stationary time series: block averaging and steady-state detection.
//!
//! # Block averaging (Flyvbjerg & Petersen 1989)
//! The standard error of the mean of a correlated series is found by the blocking
//! transformation of Flyvbjerg & Petersen (1989, J. Chem. Phys. 91:461, Eq. 20–28): the series is
//! halved repeatedly by averaging neighbouring pairs; at each level k (blocks of B = 2^k values)
//! the naive standard error SE_k = √(s²_k/n_k) (s²_k the unbiased variance of the n_k block
//! means) grows until the blocks are longer than the correlation time, where it reaches a
//! plateau. The level is chosen by the criterion of Lee et al. (2011, Phys. Rev. E 83:066706,
//! Eq. 14; also Wolff 2004, Comput. Phys. Commun. 156:143, Eq. 47): the smallest B with
//! B³ > 2 n (SE_k/SE_0)⁴, n the series length. When no level qualifies (the series is shorter
//! than a few correlation times) the largest SE_k over the levels with at least
//! [`MIN_BLOCKS`] blocks is returned and [`BlockStats::converged`] is false.
//!
//! # Steady state
//! A window [s, n) of a series is *steady* when the means of its two halves agree:
//! |m₂ − m₁| ≤ max(z √2 SE₂, r |m|) with SE₂ the block-averaged error of the later half (in a
//! stationary window both halves have the same error; taking the earlier half's would let a
//! transient there inflate its own noise estimate and pass), a significance `z` (default 2) and
//! a relative floor `r` that accepts drifts too small to matter physically when the noise is
//! tiny. [`steady_start`] returns the earliest start
//! (on a grid of candidates) from which every given series is steady over a window of at
//! least the given length.

use serde::{Deserialize, Serialize};

/// An averaged quantity: the estimator's value over the steady window and its standard error
/// (same unit). Summaries write it as two JSON keys, `x` and `x_err`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    /// The estimate.
    pub value: f64,
    /// Its standard error (Flyvbjerg–Petersen blocking, see the module documentation).
    pub std_err: f64,
}

impl Estimate {
    /// An estimate from its value and standard error.
    pub fn new(value: f64, std_err: f64) -> Self {
        Self { value, std_err }
    }
}

impl From<BlockStats> for Estimate {
    fn from(b: BlockStats) -> Self {
        Self { value: b.mean, std_err: b.std_err }
    }
}

/// Declares a summary struct whose averaged fields are [`Estimate`]s, and its flat serde
/// shape, in which each estimate `x with x_err` is the two keys `x` and `x_err` in the order
/// of declaration (so a summary file keeps one flat table that pandas or `jq` read directly).
///
/// ```text
/// summary_struct! {
///     /// Docs.
///     #[derive(Clone, Debug, PartialEq)]
///     pub struct Summary / SummaryJson {
///         /// An averaged quantity.
///         void_ratio with void_ratio_err,
///         /// A plain value.
///         steps: u64,
///     }
/// }
/// ```
macro_rules! summary_struct {
    (
        $(#[$meta:meta])*
        pub struct $name:ident / $flat:ident { $($body:tt)* }
    ) => {
        $crate::steady::summary_struct!(@munch [$(#[$meta])*] $name $flat src flat [] [] [] [] [] $($body)*);
    };
    (@munch $meta:tt $name:ident $flat:ident $s:ident $f:ident [$($typed:tt)*] [$($flatf:tt)*] [$($to:tt)*] [$($from:tt)*] [$($est:ident)*]
        $(#[doc = $doc:literal])* $field:ident with $err:ident, $($rest:tt)*) => {
        $crate::steady::summary_struct!(@munch $meta $name $flat $s $f
            [$($typed)* $(#[doc = $doc])* pub $field: $crate::steady::Estimate,]
            [$($flatf)* $field: f64, $err: f64,]
            [$($to)* $field: $s.$field.value, $err: $s.$field.std_err,]
            [$($from)* $field: $crate::steady::Estimate { value: $f.$field, std_err: $f.$err },]
            [$($est)* $field]
            $($rest)*);
    };
    (@munch $meta:tt $name:ident $flat:ident $s:ident $f:ident [$($typed:tt)*] [$($flatf:tt)*] [$($to:tt)*] [$($from:tt)*] [$($est:ident)*]
        $(#[doc = $doc:literal])* $field:ident: $ty:ty, $($rest:tt)*) => {
        $crate::steady::summary_struct!(@munch $meta $name $flat $s $f
            [$($typed)* $(#[doc = $doc])* pub $field: $ty,]
            [$($flatf)* $field: $ty,]
            [$($to)* $field: $s.$field.clone(),]
            [$($from)* $field: $f.$field,]
            [$($est)*]
            $($rest)*);
    };
    (@munch [$($meta:tt)*] $name:ident $flat:ident $s:ident $f:ident [$($typed:tt)*] [$($flatf:tt)*] [$($to:tt)*] [$($from:tt)*] [$($est:ident)*]) => {
        $($meta)*
        pub struct $name { $($typed)* }

        impl $name {
            /// The first averaged quantity whose value or standard error is not finite, if any
            /// (a summary with one is never a result).
            pub fn first_non_finite(&self) -> Option<&'static str> {
                $(
                    if !(self.$est.value.is_finite() && self.$est.std_err.is_finite()) {
                        return Some(stringify!($est));
                    }
                )*
                None
            }
        }

        impl serde::Serialize for $name {
            fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
                serde::Serialize::serialize(&$flat::from(self), serializer)
            }
        }

        impl<'de> serde::Deserialize<'de> for $name {
            fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
                <$flat as serde::Deserialize>::deserialize(deserializer).map(Self::from)
            }
        }

        #[doc = concat!("The flat serde shape of [`", stringify!($name), "`].")]
        #[derive(serde::Serialize, serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        struct $flat { $($flatf)* }

        impl From<&$name> for $flat {
            fn from($s: &$name) -> Self {
                Self { $($to)* }
            }
        }

        impl From<$flat> for $name {
            fn from($f: $flat) -> Self {
                Self { $($from)* }
            }
        }
    };
}
pub(crate) use summary_struct;

/// Fewest blocks a level may have to be used as a fallback error estimate.
pub const MIN_BLOCKS: usize = 8;

/// Mean and standard error of a correlated series.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BlockStats {
    /// Mean of the series.
    pub mean: f64,
    /// Standard error of the mean (Flyvbjerg–Petersen blocking), same unit as the series.
    pub std_err: f64,
    /// Values per block at the chosen level (B = 2^k).
    pub block_size: usize,
    /// True when the Lee et al. (2011) criterion found a plateau; false means the series is
    /// too short for a reliable error (the estimate is then a lower bound).
    pub converged: bool,
}

/// Mean and block-averaged standard error of `x` (see the module documentation).
/// An empty series gives NaN mean and error; a single value gives error NaN.
pub fn block_average(x: &[f64]) -> BlockStats {
    let n = x.len();
    if n == 0 {
        return BlockStats { mean: f64::NAN, std_err: f64::NAN, block_size: 0, converged: false };
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return BlockStats { mean, std_err: f64::NAN, block_size: 1, converged: false };
    }
    let mut level: Vec<f64> = x.to_vec();
    let mut se: Vec<(usize, usize, f64)> = Vec::new(); // (block size, blocks, SE)
    let mut b = 1usize;
    while level.len() >= 2 {
        let m = level.len();
        let mu = level.iter().sum::<f64>() / m as f64;
        let var = level.iter().map(|v| (v - mu) * (v - mu)).sum::<f64>() / (m - 1) as f64;
        se.push((b, m, (var / m as f64).sqrt()));
        level = level.chunks_exact(2).map(|p| 0.5 * (p[0] + p[1])).collect();
        b *= 2;
    }
    let se0 = se[0].2;
    if se0 == 0.0 {
        // A constant series: no fluctuation at any level.
        return BlockStats { mean, std_err: 0.0, block_size: 1, converged: true };
    }
    for &(bs, _, s) in &se {
        let b3 = (bs as f64).powi(3);
        if b3 > 2.0 * n as f64 * (s / se0).powi(4) {
            return BlockStats { mean, std_err: s, block_size: bs, converged: true };
        }
    }
    let (bs, _, s) = se
        .iter()
        .filter(|e| e.1 >= MIN_BLOCKS)
        .fold((1, 0, se0), |acc, e| if e.2 > acc.2 { *e } else { acc });
    BlockStats { mean, std_err: s, block_size: bs, converged: false }
}

/// How strict the steady-state test is.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriftTest {
    /// Significance z: the half-window means may differ by z combined standard errors
    /// (dimensionless, > 0; default 2).
    #[serde(default = "default_z")]
    pub z: f64,
    /// Relative floor r: a difference below r |mean| is accepted whatever the noise
    /// (dimensionless, ≥ 0; default 0.005).
    #[serde(default = "default_rel")]
    pub relative_tolerance: f64,
}

fn default_z() -> f64 {
    2.0
}

fn default_rel() -> f64 {
    0.005
}

impl Default for DriftTest {
    fn default() -> Self {
        Self { z: default_z(), relative_tolerance: default_rel() }
    }
}

impl DriftTest {
    /// True when the two halves of `window` have means that agree (module documentation).
    pub fn is_steady(&self, window: &[f64]) -> bool {
        if window.len() < 2 * MIN_BLOCKS {
            return false;
        }
        let (a, b) = window.split_at(window.len() / 2);
        let (sa, sb) = (block_average(a), block_average(b));
        let whole = 0.5 * (sa.mean + sb.mean);
        let diff = (sb.mean - sa.mean).abs();
        // Both halves' noise from the later half: in a stationary window they are equal, and a
        // transient in the earlier half would inflate its own error estimate and hide itself.
        let noise = std::f64::consts::SQRT_2 * sb.std_err;
        diff.is_finite() && (diff <= self.z * noise || diff <= self.relative_tolerance * whole.abs())
    }
}

/// The earliest start s (a multiple of `stride`, at least `first`) such that every series of
/// `series` is steady on [s, n) and n − s ≥ `min_window`. All series must have the same length
/// n. `None` when no such start exists.
pub fn steady_start(
    series: &[&[f64]],
    first: usize,
    stride: usize,
    min_window: usize,
    test: &DriftTest,
) -> Option<usize> {
    let n = series.first()?.len();
    debug_assert!(series.iter().all(|s| s.len() == n));
    let stride = stride.max(1);
    let mut s = first.div_ceil(stride) * stride;
    while s < n && n - s >= min_window.max(2 * MIN_BLOCKS) {
        if series.iter().all(|x| test.is_steady(&x[s..])) {
            return Some(s);
        }
        s += stride;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// AR(1) series x_{k+1} = φ x_k + √(1−φ²) ξ (unit variance): the exact standard error of
    /// the mean of n values is √((1+φ)/((1−φ) n)) for large n (e.g. Flyvbjerg & Petersen 1989,
    /// Eq. 12 with the integrated autocorrelation time τ = (1+φ)/(2(1−φ))).
    fn ar1(n: usize, phi: f64, seed: u64) -> Vec<f64> {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut x = 0.0;
        let s = (1.0 - phi * phi).sqrt();
        (0..n)
            .map(|_| {
                // Sum of 12 uniforms − 6: a unit-variance, near-Gaussian deviate.
                let g: f64 = (0..12).map(|_| rng.random::<f64>()).sum::<f64>() - 6.0;
                x = phi * x + s * g;
                x
            })
            .collect()
    }

    #[test]
    fn uncorrelated_series_gives_the_naive_error() {
        let x = ar1(1 << 14, 0.0, 1);
        let b = block_average(&x);
        let exact = 1.0 / (x.len() as f64).sqrt();
        assert!(b.converged);
        assert!((b.std_err / exact - 1.0).abs() < 0.1, "{} vs {exact}", b.std_err);
    }

    #[test]
    fn correlated_series_error_matches_the_ar1_formula() {
        // φ = 0.9: the true error is √19 ≈ 4.36 times the naive one.
        let phi = 0.9;
        let mut ratios = Vec::new();
        for seed in 0..8 {
            let x = ar1(1 << 16, phi, 10 + seed);
            let b = block_average(&x);
            let exact = ((1.0 + phi) / ((1.0 - phi) * x.len() as f64)).sqrt();
            assert!(b.converged, "seed {seed}");
            ratios.push(b.std_err / exact);
        }
        let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
        // Blocking estimates the error to ~10 % per series at this length (the error of the
        // error, √(2/(n_blocks−1)) at the chosen level); eight series average to a few %.
        assert!((mean - 1.0).abs() < 0.1, "{ratios:?}");
    }

    #[test]
    fn constant_and_tiny_series() {
        let b = block_average(&[2.0; 64]);
        assert_eq!((b.mean, b.std_err), (2.0, 0.0));
        assert!(block_average(&[]).mean.is_nan());
        assert!(block_average(&[1.0]).std_err.is_nan());
    }

    #[test]
    fn detects_the_end_of_a_transient() {
        // An exponential relaxation (time constant 200 samples) plus noise: steady once the
        // transient has decayed below the noise of the half-window means.
        let noise = ar1(4000, 0.5, 3);
        let x: Vec<f64> = noise
            .iter()
            .enumerate()
            .map(|(k, e)| 1.0 + 5.0 * (-(k as f64) / 200.0).exp() + 0.05 * e)
            .collect();
        let test = DriftTest { z: 2.0, relative_tolerance: 0.0 };
        let s = steady_start(&[&x], 0, 100, 1000, &test).expect("steady");
        // From a start s the transient adds ≈ 5·200/L e^{−s/200} (L ≈ 1500 the half length) to
        // the difference of the half means, whose noise is √2 · 0.05 √(3/1500) ≈ 0.0032 (AR(1),
        // φ = 0.5). Detection must wait until that contribution is within a few noise units
        // (it is 3 noise units at s ≈ 850) and not much longer (0.1 noise units at s ≈ 1500).
        assert!((800..=1400).contains(&s), "{s}");
        assert!(!test.is_steady(&x[..2000]));
        // A pure drift is never steady.
        let ramp: Vec<f64> = (0..4000).map(|k| k as f64 * 1e-3).collect();
        assert_eq!(steady_start(&[&ramp], 0, 100, 1000, &test), None);
    }
}
