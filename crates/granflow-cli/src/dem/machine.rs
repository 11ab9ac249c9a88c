//! `granflow dem bench machine`: this machine's ceilings for the roofline of `docs/dem.md` —
//! the bandwidth of a STREAM-like triad (McCalpin 1995, "Memory bandwidth and machine balance
//! in current high performance computers", IEEE TCCA Newsletter) over working sets that fit
//! each cache level and one that does not, and the peak floating-point rates of the
//! instruction sets the engine uses (SSE2, two f64 lanes) and could use (AVX2 and AVX-512 FMA,
//! detected at run time), each measured on one thread.
//!
//! Written here rather than taken from a crate: a roofline needs only these few loops, and the
//! instruction each one runs has to be pinned (`std::arch`), which is the whole of the work.
//! The kernels are written out one by one on purpose: a shared loop taking the operation as a
//! closure halved the measured SSE2 multiply-add rate (12.7 against 22.1 GF/s, same machine,
//! back to back), so it would no longer measure the peak.

use std::hint::black_box;
use std::time::Instant;

/// How long each measurement runs (the best of `REPEATS` timings of about this length).
const TARGET_SECONDS: f64 = 0.15;
/// Timings per measurement (the fastest is kept, as STREAM does).
const REPEATS: usize = 5;

/// Runs every measurement; a JSON object.
pub fn run() -> serde_json::Value {
    let triad: Vec<_> = [16usize << 10, 512 << 10, 8 << 20, 512 << 20]
        .iter()
        .map(|&bytes| {
            let (gbs, n) = triad_bandwidth(bytes);
            serde_json::json!({ "working_set_bytes": 3 * 8 * n, "gigabytes_per_second": gbs })
        })
        .collect();
    let mut peaks = serde_json::Map::new();
    peaks.insert("sse2_mul_add".into(), serde_json::json!(peak(sse2_mul_add) * 1e-9));
    peaks.insert("sse2_sqrt".into(), serde_json::json!(peak(sse2_sqrt) * 1e-9));
    peaks.insert("sse2_div".into(), serde_json::json!(peak(sse2_div) * 1e-9));
    #[cfg(target_arch = "x86_64")]
    {
        if is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma") {
            peaks.insert("avx2_fma".into(), serde_json::json!(peak(avx2_fma) * 1e-9));
        }
        if is_x86_feature_detected!("avx512f") {
            peaks.insert("avx512_fma".into(), serde_json::json!(peak(avx512_fma) * 1e-9));
        }
    }
    serde_json::json!({
        "problem": "machine",
        "triad": triad,
        "triad_note": "bytes counted as STREAM does: 24 per element (two reads, one write; the write's read-for-ownership not counted)",
        "peak_gigaflops": peaks,
        "peak_note": "one thread; sqrt and div count one flop per lane per operation",
    })
}

/// The triad a = b + s·c over arrays whose three together hold about `bytes`: GB/s (best of
/// `REPEATS`) and the array length.
fn triad_bandwidth(bytes: usize) -> (f64, usize) {
    let n = (bytes / 24).max(64);
    let (mut a, b, c) = (vec![0.0f64; n], vec![1.0f64; n], vec![2.0f64; n]);
    let s = black_box(0.5);
    let reps = ((TARGET_SECONDS * 2e10 / (24.0 * n as f64)) as usize).max(1);
    let mut best = f64::INFINITY;
    for _ in 0..REPEATS {
        let t0 = Instant::now();
        for _ in 0..reps {
            for ((a, b), c) in a.iter_mut().zip(&b).zip(&c) {
                *a = b + s * c;
            }
            black_box(&mut a);
        }
        best = best.min(t0.elapsed().as_secs_f64());
    }
    (24.0 * n as f64 * reps as f64 / best * 1e-9, n)
}

/// Flops per second of `kernel(iterations)` (which returns its flop count), best of `REPEATS`.
fn peak(kernel: fn(u64) -> f64) -> f64 {
    let mut iters = 1u64 << 16;
    loop {
        let t0 = Instant::now();
        black_box(kernel(iters));
        if t0.elapsed().as_secs_f64() > TARGET_SECONDS / 4.0 || iters > 1 << 40 {
            break;
        }
        iters *= 2;
    }
    (0..REPEATS)
        .map(|_| {
            let t0 = Instant::now();
            let flops = black_box(kernel(iters));
            flops / t0.elapsed().as_secs_f64()
        })
        .fold(0.0, f64::max)
}

/// Independent accumulators per kernel: enough to cover the latency of each pipe (4 cycles)
/// times the pipes (2 to 4) of current x86 cores.
const CHAINS: usize = 12;

/// `CHAINS` chains of x·m + a (SSE2 `mulpd` then `addpd`, two lanes): 4 flops per chain step.
fn sse2_mul_add(iters: u64) -> f64 {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::*;
        // SAFETY: SSE2 is part of the x86_64 baseline; the intrinsics only compute on registers.
        unsafe {
            let (m, c) = (_mm_set1_pd(black_box(0.999_999)), _mm_set1_pd(black_box(1e-9)));
            let mut x = [_mm_set1_pd(1.0); CHAINS];
            for _ in 0..iters {
                for v in &mut x {
                    *v = _mm_add_pd(_mm_mul_pd(*v, m), c);
                }
            }
            black_box(x);
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    scalar_mul_add(iters);
    (iters * CHAINS as u64 * 4) as f64
}

/// `CHAINS` chains of √(x + c) (SSE2 `sqrtpd`): 2 square roots (flops) per chain step, the add
/// not counted (it runs on another pipe and keeps the operand from collapsing to a constant).
fn sse2_sqrt(iters: u64) -> f64 {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::*;
        // SAFETY: SSE2 is part of the x86_64 baseline; the intrinsics only compute on registers.
        unsafe {
            let c = _mm_set1_pd(black_box(1.5));
            let mut x = [_mm_set1_pd(2.0); CHAINS];
            for _ in 0..iters {
                for v in &mut x {
                    *v = _mm_sqrt_pd(_mm_add_pd(*v, c));
                }
            }
            black_box(x);
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    scalar_mul_add(iters);
    (iters * CHAINS as u64 * 2) as f64
}

/// `CHAINS` chains of c / (x + c) (SSE2 `divpd`): 2 divisions (flops) per chain step, the add
/// not counted.
fn sse2_div(iters: u64) -> f64 {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::*;
        // SAFETY: SSE2 is part of the x86_64 baseline; the intrinsics only compute on registers.
        unsafe {
            let c = _mm_set1_pd(black_box(1.5));
            let mut x = [_mm_set1_pd(2.0); CHAINS];
            for _ in 0..iters {
                for v in &mut x {
                    *v = _mm_div_pd(c, _mm_add_pd(*v, c));
                }
            }
            black_box(x);
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    scalar_mul_add(iters);
    (iters * CHAINS as u64 * 2) as f64
}

/// The portable stand-in of the SSE2 kernels (other targets).
#[cfg(not(target_arch = "x86_64"))]
fn scalar_mul_add(iters: u64) {
    let (m, c) = (black_box(0.999_999f64), black_box(1e-9f64));
    let mut x = [1.0f64; 2 * CHAINS];
    for _ in 0..iters {
        for v in &mut x {
            *v = *v * m + c;
        }
    }
    black_box(x);
}

/// `CHAINS` chains of fma(x, m, c) on four lanes (AVX2 + FMA): 8 flops per chain step.
#[cfg(target_arch = "x86_64")]
fn avx2_fma(iters: u64) -> f64 {
    #[target_feature(enable = "avx2,fma")]
    fn inner(iters: u64) {
        use std::arch::x86_64::*;
        let (m, c) = (_mm256_set1_pd(black_box(0.999_999)), _mm256_set1_pd(black_box(1e-9)));
        let mut x = [_mm256_set1_pd(1.0); CHAINS];
        for _ in 0..iters {
            for v in &mut x {
                *v = _mm256_fmadd_pd(*v, m, c);
            }
        }
        black_box(x);
    }
    // SAFETY: called only after `is_x86_feature_detected!("avx2")` and `("fma")` (in `run`).
    unsafe { inner(iters) };
    (iters * CHAINS as u64 * 8) as f64
}

/// `CHAINS` chains of fma(x, m, c) on eight lanes (AVX-512F): 16 flops per chain step.
#[cfg(target_arch = "x86_64")]
fn avx512_fma(iters: u64) -> f64 {
    #[target_feature(enable = "avx512f")]
    fn inner(iters: u64) {
        use std::arch::x86_64::*;
        let (m, c) = (_mm512_set1_pd(black_box(0.999_999)), _mm512_set1_pd(black_box(1e-9)));
        let mut x = [_mm512_set1_pd(1.0); CHAINS];
        for _ in 0..iters {
            for v in &mut x {
                *v = _mm512_fmadd_pd(*v, m, c);
            }
        }
        black_box(x);
    }
    // SAFETY: called only after `is_x86_feature_detected!("avx512f")` (in `run`).
    unsafe { inner(iters) };
    (iters * CHAINS as u64 * 16) as f64
}
