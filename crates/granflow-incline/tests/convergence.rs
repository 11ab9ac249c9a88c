//! Observed order of accuracy of the discretisation (Eq. 6.23–6.26 are second order) when N grows
//! at fixed h = H/d. The reference is the problem's own finer grids (Richardson), so the test
//! checks the order, not values.
//!
//! Measured (docs/incline.md): on Table 6.5 the order of max|Δû| over the coarse nodes rises
//! 1.54, 1.84, 1.94 for the grid triples starting at N = 19, 37, 73; on Table 6.4 (rough base,
//! thin basal temperature layer) T̂ at the base converges more slowly (1.0, 1.3, 1.6 from N = 21 on):
//! the thesis's grids are pre-asymptotic there.

mod common;

use common::{solved, thesis_case};

/// Observed orders (v_s, û, T̂) from three grids with N − 1 = m, 2m, 4m intervals: the maximum
/// differences at the coarse nodes shrink by 2^p.
fn observed_orders(table: &str, m: usize) -> [f64; 3] {
    let mut sols = Vec::new();
    for k in 0..3 {
        let mut p = thesis_case(table);
        p.geometry.nodes = m * (1 << k) + 1;
        let r = solved(&p);
        sols.push((p.geometry.nodes, r.state));
    }
    let at = |s: &(usize, Vec<f64>), field: usize, i: usize, stride: usize| s.1[field * s.0 + i * stride];
    let diff = |a: usize, b: usize, field: usize| {
        (0..=m)
            .map(|i| (at(&sols[a], field, i, 1 << a) - at(&sols[b], field, i, 1 << b)).abs())
            .fold(0.0, f64::max)
    };
    [0, 1, 2].map(|field| (diff(0, 1, field) / diff(1, 2, field)).log2())
}

#[test]
fn second_order_convergence_on_the_flat_base_case() {
    // Table 6.5 (flat base, h = 18): N = 73, 145, 289.
    let orders = observed_orders("6.5", 72);
    eprintln!("observed orders (v_s, û, T̂): {orders:?}");
    for (name, p) in ["v_s", "û", "T̂"].iter().zip(orders) {
        // Second order, within the ±0.15 that the remaining pre-asymptotic drift (1.84 → 1.94 between
        // successive triples) leaves.
        assert!((1.85..=2.15).contains(&p), "{name}: observed order {p}");
    }
}
