//! Neighbour search: cell lists with a Verlet skin, a half pair list and a fixed-order CSR.
//!
//! * Cells are at least (2 R_max + skin) wide, so a polydisperse packing only pays for the
//!   largest size in the stencil width (27 cells), not in the number of candidate pairs per
//!   small sphere: the candidates are those within one cell of it.
//! * Along a periodic axis the grid spans the box; along an open axis it spans the particles'
//!   current extent (rebuilt each time).
//! * Each pair is stored once as (a, b) = (the sphere being scanned, its partner), so each
//!   sphere's pairs are contiguous, with the periodic image of `b` as a shift index into 27
//!   shift vectors. (The history is keyed by the unordered pair of ids; see `sim`.)
//! * Pairs are produced in particle order, block by block in parallel and concatenated in block
//!   order, so the list (and everything summed over it) is identical for any thread count.
//! * `pair_starts_into` gives each particle's range of pairs as `a`.

use rayon::prelude::*;

use crate::domain::Domain;
use crate::vec3::{Vec3, norm2};

/// The 27 periodic shift vectors; index = (sx+1) + 3(sy+1) + 9(sz+1) for images s ∈ {−1, 0, 1}.
pub(crate) fn shift_table(domain: &Domain) -> [Vec3; 27] {
    let l = domain.lengths();
    let mut t = [[0.0; 3]; 27];
    for (k, v) in t.iter_mut().enumerate() {
        let s = [(k % 3) as f64 - 1.0, ((k / 3) % 3) as f64 - 1.0, (k / 9) as f64 - 1.0];
        *v = [s[0] * l[0], s[1] * l[1], s[2] * l[2]];
    }
    t
}

/// A uniform cell grid over the particles.
pub(crate) struct CellGrid {
    lo: Vec3,
    inv_size: Vec3,
    n: [usize; 3],
    periodic: [bool; 3],
}

impl CellGrid {
    /// Grid with cells at least `min_cell` wide (capped so that cells ≤ 4 N + 64).
    pub(crate) fn new(domain: &Domain, positions: &[Vec3], min_cell: f64) -> Self {
        let mut lo = [0.0; 3];
        let mut len = [0.0; 3];
        for k in 0..3 {
            if domain.periodic[k] {
                lo[k] = domain.lo[k];
                len[k] = domain.hi[k] - domain.lo[k];
            } else {
                let (mut a, mut b) = (f64::INFINITY, f64::NEG_INFINITY);
                for x in positions {
                    a = a.min(x[k]);
                    b = b.max(x[k]);
                }
                if !a.is_finite() {
                    a = domain.lo[k];
                    b = domain.hi[k];
                }
                lo[k] = a - 1e-9 * (1.0 + a.abs());
                len[k] = (b - lo[k]).max(min_cell) * (1.0 + 1e-12) + 1e-12;
            }
        }
        let mut cell = min_cell;
        let cap = 4 * positions.len() + 64;
        let count = |c: f64| -> [usize; 3] {
            let mut n = [1usize; 3];
            for k in 0..3 {
                n[k] = ((len[k] / c).floor() as usize).max(1);
            }
            n
        };
        let mut n = count(cell);
        while n[0] * n[1] * n[2] > cap {
            cell *= 1.26;
            n = count(cell);
        }
        let inv_size = [n[0] as f64 / len[0], n[1] as f64 / len[1], n[2] as f64 / len[2]];
        Self { lo, inv_size, n, periodic: domain.periodic }
    }

    #[inline]
    fn coords(&self, x: &Vec3) -> [usize; 3] {
        let mut c = [0usize; 3];
        for k in 0..3 {
            let f = ((x[k] - self.lo[k]) * self.inv_size[k]).floor();
            c[k] = if f < 0.0 { 0 } else { (f as usize).min(self.n[k] - 1) };
        }
        c
    }

    /// Linear cell index of a position.
    #[inline]
    pub(crate) fn index(&self, x: &Vec3) -> usize {
        let c = self.coords(x);
        c[0] + self.n[0] * (c[1] + self.n[1] * c[2])
    }

    /// Morton (Z-order) key of a position's cell: interleaved bits of the cell coordinates, so
    /// that sorting by it keeps spheres that are close in space close in memory along all axes.
    pub(crate) fn morton_key(&self, x: &Vec3) -> u64 {
        fn spread(v: u64) -> u64 {
            let mut x = v & 0x1f_ffff;
            x = (x | (x << 32)) & 0x1f00000000ffff;
            x = (x | (x << 16)) & 0x1f0000ff0000ff;
            x = (x | (x << 8)) & 0x100f00f00f00f00f;
            x = (x | (x << 4)) & 0x10c30c30c30c30c3;
            (x | (x << 2)) & 0x1249249249249249
        }
        let c = self.coords(x);
        spread(c[0] as u64) | (spread(c[1] as u64) << 1) | (spread(c[2] as u64) << 2)
    }

    pub(crate) fn num_cells(&self) -> usize {
        self.n[0] * self.n[1] * self.n[2]
    }
}

/// Counting sort of particles by cell: returns (cell_start, members) with members in index order
/// within each cell (stable).
pub(crate) fn bin(grid: &CellGrid, positions: &[Vec3]) -> (Vec<u32>, Vec<u32>, Vec<u32>) {
    let nc = grid.num_cells();
    let cell_of: Vec<u32> = positions.par_iter().map(|x| grid.index(x) as u32).collect();
    let mut start = vec![0u32; nc + 1];
    for &c in &cell_of {
        start[c as usize + 1] += 1;
    }
    for k in 0..nc {
        start[k + 1] += start[k];
    }
    let mut fill = start.clone();
    let mut members = vec![0u32; positions.len()];
    for (i, &c) in cell_of.iter().enumerate() {
        members[fill[c as usize] as usize] = i as u32;
        fill[c as usize] += 1;
    }
    (start, members, cell_of)
}

/// The pairs found by the search, as columns, sorted by `a`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub(crate) struct PairColumns {
    /// The sphere being scanned (non-decreasing).
    pub a: Vec<u32>,
    /// Its partner.
    pub b: Vec<u32>,
    /// Periodic image of `b`: index into [`shift_table`].
    pub shift: Vec<u8>,
}

/// The 13 "forward" offsets of the half stencil plus the cell itself (first).
const HALF_STENCIL: [[i64; 3]; 14] = [
    [0, 0, 0],
    [1, 0, 0],
    [-1, 1, 0],
    [0, 1, 0],
    [1, 1, 0],
    [-1, -1, 1],
    [0, -1, 1],
    [1, -1, 1],
    [-1, 0, 1],
    [0, 0, 1],
    [1, 0, 1],
    [-1, 1, 1],
    [0, 1, 1],
    [1, 1, 1],
];

/// Index of the shift vector for "no image" in [`shift_table`].
pub(crate) const NO_SHIFT: u8 = 13;

impl CellGrid {
    /// The half-stencil neighbours of cell `c` that exist: (cell, shift index), in stencil order.
    fn stencil(&self, c: usize, out: &mut [(u32, u8); 14]) -> usize {
        let gn = self.n;
        let cc = [c % gn[0], (c / gn[0]) % gn[1], c / (gn[0] * gn[1])];
        // Interior cells (the common case): plain linear offsets, no image.
        if (0..3).all(|k| cc[k] >= 1 && cc[k] + 1 < gn[k]) {
            for (e, o) in out.iter_mut().zip(HALF_STENCIL) {
                let off = o[0] + gn[0] as i64 * (o[1] + gn[1] as i64 * o[2]);
                *e = ((c as i64 + off) as u32, NO_SHIFT);
            }
            return 14;
        }
        let mut len = 0;
        'o: for o in HALF_STENCIL {
            let mut ncell = [0usize; 3];
            let mut img = [0i64; 3];
            for k in 0..3 {
                let m = cc[k] as i64 + o[k];
                let nk = gn[k] as i64;
                if m < 0 || m >= nk {
                    if !self.periodic[k] {
                        continue 'o;
                    }
                    img[k] = if m < 0 { -1 } else { 1 };
                    ncell[k] = m.rem_euclid(nk) as usize;
                } else {
                    ncell[k] = m as usize;
                }
            }
            let sidx = ((img[0] + 1) + 3 * (img[1] + 1) + 9 * (img[2] + 1)) as u8;
            out[len] = ((ncell[0] + gn[0] * (ncell[1] + gn[1] * ncell[2])) as u32, sidx);
            len += 1;
        }
        len
    }
}

/// [`find_pairs_into`] into new columns (tests).
#[cfg(test)]
pub(crate) fn find_pairs(
    domain: &Domain,
    positions: &[Vec3],
    radius: &[f64],
    free: &[bool],
    skin: f64,
) -> PairColumns {
    let mut out = PairColumns::default();
    find_pairs_into(domain, positions, radius, free, skin, &mut out);
    out
}

/// Finds all pairs with |x_b + shift − x_a| < R_a + R_b + skin, skipping pairs of two
/// non-free spheres. Each sphere is scanned against its own cell and the 13 forward
/// neighbours of the half stencil (every unordered cell pair once); the candidates' positions
/// are read from a copy in cell order, so each cell's members are contiguous in memory. Blocks
/// of spheres run in parallel and are concatenated in order, so the list (sphere-major, then
/// stencil and cell order) is independent of the thread count.
///
/// `out`'s columns are cleared first and their capacity is reused.
pub(crate) fn find_pairs_into(
    domain: &Domain,
    positions: &[Vec3],
    radius: &[f64],
    free: &[bool],
    skin: f64,
    out: &mut PairColumns,
) {
    out.a.clear();
    out.b.clear();
    out.shift.clear();
    let n = positions.len();
    if n == 0 {
        return;
    }
    let rmax = radius.iter().cloned().fold(0.0, f64::max);
    let grid = CellGrid::new(domain, positions, 2.0 * rmax + skin);
    let (start, members, cell_of) = bin(&grid, positions);
    // (x, y, z, R) and the free flag of each member, in cell order; each sphere's slot.
    let sorted: Vec<[f64; 4]> = members
        .iter()
        .map(|&j| {
            let x = positions[j as usize];
            [x[0], x[1], x[2], radius[j as usize]]
        })
        .collect();
    let sorted_free: Vec<bool> = members.iter().map(|&j| free[j as usize]).collect();
    let mut slot_of = vec![0u32; n];
    for (s, &j) in members.iter().enumerate() {
        slot_of[j as usize] = s as u32;
    }
    let shifts = shift_table(domain);
    const BLOCK: usize = 1024;
    let blocks: Vec<(Vec<u32>, Vec<u8>, Vec<u32>)> = (0..n.div_ceil(BLOCK))
        .into_par_iter()
        .map(|blk| {
            let lo = blk * BLOCK;
            let hi = ((blk + 1) * BLOCK).min(n);
            let mut bs = Vec::with_capacity((hi - lo) * 8);
            let mut shs = Vec::with_capacity((hi - lo) * 8);
            let mut counts = Vec::with_capacity(hi - lo);
            let mut st = [(0u32, 0u8); 14];
            // The stencil of the current cell as runs of consecutive slots (neighbour cells
            // adjacent along x are adjacent in the cell-ordered copy): (first, end, shift,
            // includes the own cell through an image).
            let mut runs = [(0usize, 0usize, 0u8, false); 14];
            let mut nruns = 0;
            let mut own_run = false;
            let mut run_cell = usize::MAX;
            for i in lo..hi {
                let before = bs.len();
                let c = cell_of[i] as usize;
                if c != run_cell {
                    let len = grid.stencil(c, &mut st);
                    nruns = 0;
                    for (k, &(other, sidx)) in st[..len].iter().enumerate() {
                        let other = other as usize;
                        let (s0, s1) = (start[other] as usize, start[other + 1] as usize);
                        let own = other == c && k > 0;
                        if nruns > 0 {
                            let r = &mut runs[nruns - 1];
                            if r.2 == sidx && r.1 == s0 {
                                r.1 = s1;
                                r.3 |= own;
                                continue;
                            }
                        }
                        runs[nruns] = (s0, s1, sidx, own);
                        nruns += 1;
                    }
                    // The first stencil entry is the own cell without image (its own run).
                    own_run = st[0] == (c as u32, NO_SHIFT);
                    run_cell = c;
                }
                let xi = positions[i];
                let ri = radius[i] + skin;
                let fi = free[i];
                for (k, &(s0, s1, sidx, check_self)) in runs[..nruns].iter().enumerate() {
                    // Own cell without image: unordered pairs once (j > i; members are in
                    // index order, so the slots after i's). The own cell through an image
                    // (one cell along a periodic axis): every j ≠ i.
                    let s0 = if k == 0 && own_run { slot_of[i] as usize + 1 } else { s0 };
                    let sh = shifts[sidx as usize];
                    let x0 = [xi[0] - sh[0], xi[1] - sh[1], xi[2] - sh[2]];
                    for (t, xj) in sorted[s0..s1].iter().enumerate() {
                        let d = [xj[0] - x0[0], xj[1] - x0[1], xj[2] - x0[2]];
                        let cut = ri + xj[3];
                        if norm2(d) < cut * cut {
                            let s = s0 + t;
                            let j = members[s];
                            if (fi || sorted_free[s]) && !(check_self && j as usize == i) {
                                bs.push(j);
                                shs.push(sidx);
                            }
                        }
                    }
                }
                counts.push((bs.len() - before) as u32);
            }
            (bs, shs, counts)
        })
        .collect();
    let total = blocks.iter().map(|b| b.0.len()).sum();
    out.a.reserve(total);
    out.b.reserve(total);
    out.shift.reserve(total);
    let mut i = 0u32;
    for (bs, shs, counts) in blocks {
        out.b.extend_from_slice(&bs);
        out.shift.extend_from_slice(&shs);
        for c in counts {
            out.a.extend(std::iter::repeat_n(i, c as usize));
            i += 1;
        }
    }
}

/// First pair of each particle in a pair list sorted by `a`, into `start` (n + 1 entries):
/// particle i's pairs as `a` are `start[i] .. start[i + 1]`.
pub(crate) fn pair_starts_into(n: usize, pairs_a: &[u32], start: &mut Vec<u32>) {
    debug_assert!(pairs_a.windows(2).all(|w| w[0] <= w[1]), "pairs must be sorted by a");
    start.clear();
    start.resize(n + 1, 0);
    for &a in pairs_a {
        start[a as usize + 1] += 1;
    }
    for k in 0..n {
        start[k + 1] += start[k];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vec3::sub;

    fn pairs_of(p: PairColumns) -> Vec<(u32, u32)> {
        p.a.iter().zip(&p.b).map(|(&a, &b)| (a.min(b), a.max(b))).collect()
    }

    fn brute(domain: &Domain, x: &[Vec3], r: &[f64], skin: f64) -> Vec<(u32, u32)> {
        let mut v = Vec::new();
        for i in 0..x.len() {
            for j in i + 1..x.len() {
                let d = domain.minimum_image(sub(x[j], x[i]));
                let c = r[i] + r[j] + skin;
                if norm2(d) < c * c {
                    v.push((i as u32, j as u32));
                }
            }
        }
        v
    }

    #[test]
    fn tiny_periodic_grids_find_every_image_once() {
        // Two cells along x and one along y (coarse cells): the stencil reaches the same cell
        // through images; the result must still equal the brute force.
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
        let domain = Domain { lo: [0.0; 3], hi: [2.0, 1.0, 3.0], periodic: [true, true, true] };
        let n = 60;
        let x: Vec<Vec3> = (0..n)
            .map(|_| [rng.random::<f64>() * 2.0, rng.random::<f64>(), rng.random::<f64>() * 3.0])
            .collect();
        let r = vec![0.2; n];
        let free = vec![true; n];
        let mut got: Vec<(u32, u32)> = pairs_of(find_pairs(&domain, &x, &r, &free, 0.05));
        got.sort();
        assert_eq!(got, brute(&domain, &x, &r, 0.05));
    }

    #[test]
    fn cell_search_equals_brute_force_polydisperse_periodic() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
        let domain = Domain { lo: [0.0; 3], hi: [6.0, 5.0, 7.0], periodic: [true, true, false] };
        let n = 400;
        let x: Vec<Vec3> = (0..n)
            .map(|_| [rng.random::<f64>() * 6.0, rng.random::<f64>() * 5.0, rng.random::<f64>() * 7.0])
            .collect();
        let r: Vec<f64> = (0..n).map(|_| 0.1 + 0.2 * rng.random::<f64>()).collect();
        let free = vec![true; n];
        let mut got: Vec<(u32, u32)> = pairs_of(find_pairs(&domain, &x, &r, &free, 0.05));
        got.sort();
        let want = brute(&domain, &x, &r, 0.05);
        assert_eq!(got, want);
    }
}
