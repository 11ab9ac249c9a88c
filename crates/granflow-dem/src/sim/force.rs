//! The force pass: chunks of spheres in parallel, a distance sweep and a contact sweep in
//! lanes, cross-chunk contributions gathered in chunk order, wall contacts, group and wall loads.

use crate::contact::{LawTable, PackedInput, PackedKernel, PairInput, PairOutput};
use crate::group::{Load, Motion};
use crate::lanes::{F2, F4, Lanes, VL, cross_l, unpack};
use crate::neighbor;
use crate::passes::{Pass, timed};
use crate::vec3::{Vec3, add, axpy, cross, scale, sub};

use super::*;

impl Simulation {
    /// The force pass; with `kick = Some((h, g))` it ends with the second half kick of the
    /// free spheres (v += h (F/m + g), ω += h T/I), fused with writing their forces.
    pub(crate) fn force_pass(&mut self, dt: f64, kick: Option<(f64, Vec3)>) {
        // Take the table out for the pass (moving Vecs allocates nothing), dispatch once.
        let law = std::mem::replace(&mut self.law, LawTable::Hooke { pairs: Vec::new(), walls: Vec::new() });
        match &law {
            LawTable::Hertz { pairs, walls } => self.force_pass_with(pairs, walls, dt, kick),
            LawTable::Hooke { pairs, walls } => self.force_pass_with(pairs, walls, dt, kick),
        }
        self.law = law;
    }

    pub(crate) fn force_pass_with<K: PackedKernel>(
        &mut self,
        table: &[K],
        wtable: &[K],
        dt: f64,
        kick: Option<(f64, Vec3)>,
    ) {
        let n = self.particles.len();
        let nchunks = n.div_ceil(CHUNK);
        let pl = &mut self.pairs;
        let ctx = PassCtx {
            geo: &self.geo,
            kin: &self.kin,
            table,
            ns: self.cfg.species.len(),
            dt,
            shifts: neighbor::shift_table(&self.cfg.domain),
            pa: &pl.a,
            pb: &pl.b,
            psh: &pl.shift,
            a_start: &pl.a_start,
        };
        // Phase 1: each chunk of particles computes its pairs (those whose `a` it holds) in
        // pair order and sums them into its own accumulators (force, n × Ft); a contribution
        // to a `b` of another chunk goes to the chunk's outbox, in pair order. Chunks never
        // write each other's data.
        let acc = &mut self.scratch;
        acc.resize(n, ForceSums::default());
        self.outbox.resize_with(nchunks, ChunkBufs::default);
        let cols = PairCols { state: &mut pl.state, rec: &mut pl.rec };
        ctx.chunks(0, nchunks, cols, acc, &mut self.outbox);
        timed(Pass::Finish, n, || self.finish_force_pass(wtable, dt, kick));
    }

    /// Phases 2 and 3 of [`Simulation::force_pass_with`]: the cross-chunk sums, the wall
    /// contacts and the per-sphere totals (with the second half kick when `kick` is given).
    fn finish_force_pass<K: PackedKernel>(&mut self, wtable: &[K], dt: f64, kick: Option<(f64, Vec3)>) {
        let nw = self.walls.len();
        let acc = &mut self.scratch;
        // Phase 2: the outboxes in chunk order, i.e. every cross-chunk contribution in pair
        // order (few: the pairs across chunk borders that touch). The chunks are fixed (never
        // derived from the thread count), so every sum is formed in the same order for any
        // number of threads: results are bit-identical.
        for ob in &self.outbox {
            for e in &ob.cross {
                let a = &mut acc[e.b as usize].0;
                for c in 0..3 {
                    a[c] -= e.v[c];
                    a[SUM_CROSS + c] += e.v[SUM_CROSS + c];
                }
            }
        }
        // Wall contacts, in fixed order (their forces are added per sphere below).
        let wl = &mut self.wall_pairs;
        for load in &mut self.wall_loads {
            *load = Load::default();
        }
        let p = &self.particles;
        for k in 0..wl.p.len() {
            let i = wl.p[k] as usize;
            let w = &self.walls[wl.w[k] as usize];
            let x = p.position[i];
            let gap = w.gap(x);
            let dist = gap.distance;
            let ri = p.radius[i];
            let slot = &mut wl.slots[k];
            if dist >= ri {
                *slot = ContactSlot::default();
                continue;
            }
            let n = scale(gap.normal, -1.0);
            let om = p.spin[i];
            // The contact point on the wall surface (for a plane: the wall's velocity everywhere).
            let cp = axpy(x, dist, n);
            let vrel = sub(add(p.velocity[i], cross(scale(om, ri), n)), w.surface_velocity(cp));
            let inp = PairInput {
                normal: n,
                overlap: ri - dist,
                relative_velocity: vrel,
                effective_radius: ri,
                effective_mass: match self.clump_of[i] {
                    NO_BODY => p.mass[i],
                    b => self.bodies.mass[b as usize],
                },
            };
            let c = &wtable[p.species[i] as usize * nw + wl.w[k] as usize];
            let out = c.evaluate(&inp, &mut slot.hist, dt);
            slot.force = out.force;
            slot.cross = cross(n, out.tangential);
            slot.normal_force = out.normal_force;
            slot.state = IN_CONTACT | if out.sliding { SLIDING } else { 0 };
            let wlk = &mut self.wall_loads[wl.w[k] as usize];
            wlk.force = sub(wlk.force, out.force);
            // Torque about the wall's reference point of the reaction at the contact point.
            let arm = self.cfg.domain.minimum_image(sub(cp, w.reference_point()));
            wlk.torque = sub(wlk.torque, cross(arm, out.force));
        }
        // Phase 3, per sphere: pair sum, then its wall contacts in list order; optionally the
        // second half kick.
        let p = &mut self.particles;
        let cols = FinishCols {
            force: &mut p.force,
            torque: &mut p.torque,
            v: &mut p.velocity,
            w: &mut p.spin,
            acc,
            radius: &p.radius,
            im: &p.inv_mass,
            ii: &p.inv_inertia,
            free: &self.single,
            lo: 0,
        };
        let walls = WallSums { start: &wl.start, slots: &wl.slots };
        par_split(cols, CHUNK, &|c: FinishCols<'_>| c.run(&walls, kick), |(), ()| ());
    }

    pub(crate) fn record_loads(&mut self) {
        let p = &self.particles;
        for (gi, g) in self.groups.iter_mut().enumerate() {
            if g.motion == Motion::Free && gi == 0 {
                continue;
            }
            let mut f = [0.0; 3];
            let mut t = [0.0; 3];
            for &k in &self.group_members[gi] {
                let k = k as usize;
                f = add(f, p.force[k]);
                let arm = self.cfg.domain.minimum_image(sub(p.position[k], g.center));
                t = add(t, add(cross(arm, p.force[k]), p.torque[k]));
            }
            g.force = f;
            g.torque = t;
        }
    }
}

/// Hints the CPU to fetch the cache line of `x` (no effect on results).
#[inline(always)]
pub(crate) fn prefetch<T>(x: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch is only a hint: it never faults, reads no value into the program and
    // cannot change its behaviour; `x` is a valid reference anyway.
    unsafe {
        std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(x as *const T as *const i8);
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = x;
}

/// Particles per force-pass chunk. Fixed, never derived from the thread count: the chunks
/// define the order of every force sum (see `force_pass_with`).
pub(crate) const CHUNK: usize = super::FORCE_CHUNK;

/// How many pairs ahead the distance sweep of the force pass prefetches partner positions.
pub(crate) const AHEAD: usize = 12;

/// How many contacts ahead the contact sweep prefetches partner kinematics and history.
pub(crate) const AHEAD2: usize = 8;

/// What the pair kernel reads in the force pass.
pub(crate) struct PassCtx<'a, K> {
    pub(crate) geo: &'a [PackedGeometry],
    pub(crate) kin: &'a [PackedKinematics],
    pub(crate) table: &'a [K],
    pub(crate) ns: usize,
    pub(crate) dt: f64,
    pub(crate) shifts: [Vec3; 27],
    pub(crate) pa: &'a [u32],
    pub(crate) pb: &'a [u32],
    pub(crate) psh: &'a [u8],
    pub(crate) a_start: &'a [u32],
}

/// The per-pair output columns of a contiguous range of pairs.
pub(crate) struct PairCols<'a> {
    pub(crate) state: &'a mut [u8],
    pub(crate) rec: &'a mut [PairRecord],
}

impl<'a> PairCols<'a> {
    pub(crate) fn split_at(self, mid: usize) -> (PairCols<'a>, PairCols<'a>) {
        let (s0, s1) = self.state.split_at_mut(mid);
        let (r0, r1) = self.rec.split_at_mut(mid);
        (PairCols { state: s0, rec: r0 }, PairCols { state: s1, rec: r1 })
    }
}

/// Reused buffers of one force-pass chunk.
#[derive(Clone, Debug, Default)]
pub(crate) struct ChunkBufs {
    /// Its contributions to spheres of other chunks, in pair order.
    pub(crate) cross: Vec<CrossEntry>,
    /// The touching pairs found by the distance sweep: (pair index in the chunk) << 32 | a.
    pub(crate) hits: Vec<u64>,
}

/// A contribution of a pair to a sphere `b` of another chunk: −(force on a), n × Ft.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CrossEntry {
    pub(crate) b: u32,
    pub(crate) v: [f64; 6],
}

impl<K: PackedKernel> PassCtx<'_, K> {
    /// Runs chunks `c0 .. c1` (`cols` and `acc` cover exactly their pairs and particles),
    /// splitting the range in halves for rayon; the arithmetic of each chunk is the same
    /// however the halves are scheduled.
    pub(crate) fn chunks(
        &self,
        c0: usize,
        c1: usize,
        cols: PairCols<'_>,
        acc: &mut [ForceSums],
        outbox: &mut [ChunkBufs],
    ) {
        match c1 - c0 {
            0 => {}
            1 => self.chunk(c0, cols, acc, &mut outbox[0]),
            len => {
                let mid = c0 + len / 2;
                let n = self.a_start.len() - 1;
                let p0 = self.a_start[c0 * CHUNK] as usize;
                let pm = self.a_start[(mid * CHUNK).min(n)] as usize;
                let (l, r) = cols.split_at(pm - p0);
                let (al, ar) = acc.split_at_mut((mid - c0) * CHUNK);
                let (ol, or) = outbox.split_at_mut(mid - c0);
                rayon::join(|| self.chunks(c0, mid, l, al, ol), || self.chunks(mid, c1, r, ar, or));
            }
        }
    }

    /// One chunk: particles `c·CHUNK ..` (`acc.len()` of them) and their pairs as `a`, in pair
    /// order. Each particle's accumulator receives, in pair order, the contributions of the
    /// chunk's pairs to it (as `a` or as `b`).
    ///
    /// Two sweeps: the first checks the distance of every pair and appends the touching ones
    /// to `bufs.hits` without a branch on the outcome (about one pair in five touches, in no
    /// pattern a branch predictor could learn); the second evaluates the touching pairs in
    /// the same (pair) order, so every sum is formed exactly as in a single sweep, while the
    /// long dependency chains of consecutive contacts (square roots, divisions) overlap
    /// instead of being cut by mispredicted branches.
    pub(crate) fn chunk(&self, c: usize, cols: PairCols<'_>, acc: &mut [ForceSums], bufs: &mut ChunkBufs) {
        let lo = c * CHUNK;
        let hi = lo + acc.len();
        let p0 = self.a_start[lo] as usize;
        let np = self.a_start[hi] as usize - p0;
        bufs.cross.clear();
        let hits = &mut bufs.hits;
        if hits.len() < np {
            hits.resize(np, 0);
        }
        for l in acc.iter_mut() {
            *l = ForceSums::default();
        }
        let PairCols { state, rec } = cols;
        assert!(state.len() == np && rec.len() == np);
        let pb = &self.pb[p0..p0 + np];
        let psh = &self.psh[p0..p0 + np];
        // Sweep 1: distances. `hits` receives (pair index in the chunk) << 32 | a.
        let nh = timed(Pass::DistanceSweep, np, || {
            self.distance_sweep(lo, hi, p0, pb, psh, state, &mut hits[..np])
        });
        // Sweep 2: the touching pairs, in pair order, four (then two) at a time in lanes
        // (`PackedKernel`: exactly the bits of one at a time); their contributions are added
        // in pair order.
        timed(Pass::ContactSweep, nh, || {
            let dt = self.dt;
            let mut h = 0;
            while h + 4 <= nh {
                self.contacts_packed::<F4, 4>(&hits[h..nh], state, rec, acc, lo, &mut bufs.cross);
                h += 4;
            }
            while h + 2 <= nh {
                self.contacts_packed::<F2, 2>(&hits[h..nh], state, rec, acc, lo, &mut bufs.cross);
                h += 2;
            }
            if h < nh {
                let e = hits[h];
                let (j, i) = ((e >> 32) as usize, (e & 0xffff_ffff) as usize);
                let b = pb[j] as usize;
                let (inp, c) = self.input(i, b, psh[j]);
                if state[j] == 0 {
                    rec[j].hist = [0.0; 3];
                }
                let o = c.evaluate(&inp, &mut rec[j].hist, dt);
                let v = store(&inp, &o, &mut state[j], &mut rec[j]);
                accumulate(acc, lo, i, b, v, &mut bufs.cross);
            }
        });
    }

    /// Sweep 1 of [`PassCtx::chunk`] over the pairs of spheres `lo .. hi` (`pb`, `psh`,
    /// `state` hold exactly those pairs, the first being pair `p0`): appends the touching
    /// pairs to `hits` as (pair index in the chunk) << 32 | a, zeroes the state of every pair
    /// out of contact, returns the number of hits. Kept out of line: the sweep runs over every
    /// pair of the list and is its own small loop.
    #[allow(clippy::too_many_arguments)]
    #[inline(never)]
    pub(crate) fn distance_sweep(
        &self,
        lo: usize,
        hi: usize,
        p0: usize,
        pb: &[u32],
        psh: &[u8],
        state: &mut [u8],
        hits: &mut [u64],
    ) -> usize {
        let geo = self.geo;
        let shifts = &self.shifts;
        let np = pb.len();
        let pa = &self.pa[p0..p0 + np];
        debug_assert!(self.a_start[lo] as usize == p0 && self.a_start[hi] as usize == p0 + np);
        let mut nh = 0;
        // One flat loop over the pairs (their `a` from its column), not a loop over the
        // spheres with an inner loop over their few pairs: the exit of that inner loop (after
        // 0 to 10 pairs, in no pattern) was a mispredicted branch for nearly every sphere.
        // Two pairs per iteration, in lanes (lane by lane the scalar arithmetic of `input`).
        let mut j = 0;
        while j + 2 <= np {
            for &bn in pb.get(j + AHEAD..j + AHEAD + 2).unwrap_or(&[]) {
                // Partners of pairs a few iterations ahead: their data arrive while these
                // pairs are checked (the sweep is bound by the latency of these loads).
                prefetch(&geo[bn as usize]);
            }
            let (a, b) = ([pa[j], pa[j + 1]], [pb[j], pb[j + 1]]);
            let (xa, xb) = (a.map(|a| &geo[a as usize].0), b.map(|b| &geo[b as usize].0));
            let sh = [&shifts[psh[j] as usize], &shifts[psh[j + 1] as usize]];
            let d: [F2; 3] = std::array::from_fn(|c| {
                F2::new(xb[0][c], xb[1][c]) + F2::new(sh[0][c], sh[1][c]) - F2::new(xa[0][c], xa[1][c])
            });
            let rsum =
                F2::new(xa[0][GEO_RADIUS], xa[1][GEO_RADIUS]) + F2::new(xb[0][GEO_RADIUS], xb[1][GEO_RADIUS]);
            let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            // r2 < rsum², as rsum² > r2 (false for NaN either way).
            let touching = (rsum * rsum).gt(r2).get();
            for k in 0..2 {
                // Written always, kept only when touching (the next write lands on it
                // otherwise): no branch on `touching`.
                hits[nh] = ((j + k) as u64) << 32 | a[k] as u64;
                nh += touching[k] as usize;
                // A pair out of contact has no state (a contact that just opened loses its
                // history; its record is left as it is, see `PairList::slot`).
                state[j + k] *= touching[k] as u8;
            }
            j += 2;
        }
        if j < np {
            let (a, b) = (pa[j], pb[j]);
            let (xa, xb) = (&geo[a as usize].0, &geo[b as usize].0);
            let sh = &shifts[psh[j] as usize];
            let d = [xb[0] + sh[0] - xa[0], xb[1] + sh[1] - xa[1], xb[2] + sh[2] - xa[2]];
            let rsum = xa[GEO_RADIUS] + xb[GEO_RADIUS];
            let touching = d[0] * d[0] + d[1] * d[1] + d[2] * d[2] < rsum * rsum;
            hits[nh] = (j as u64) << 32 | a as u64;
            nh += touching as usize;
            state[j] *= touching as u8;
        }
        nh
    }

    /// Evaluates the first `N` contacts of `hits` (entries as in [`PassCtx::chunk`]) in lanes,
    /// stores their records and adds their contributions in pair order.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(crate) fn contacts_packed<L: Lanes<N>, const N: usize>(
        &self,
        hits: &[u64],
        state: &mut [u8],
        rec: &mut [PairRecord],
        acc: &mut [ForceSums],
        lo: usize,
        cross: &mut Vec<CrossEntry>,
    ) {
        let pb = &self.pb[self.a_start[lo] as usize..];
        let psh = &self.psh[self.a_start[lo] as usize..];
        for &e in hits.get(AHEAD2..AHEAD2 + N).unwrap_or(&[]) {
            // Partner kinematics and the pair's history of a contact a few ahead.
            let j = (e >> 32) as usize;
            prefetch(&self.kin[pb[j] as usize]);
            prefetch(&rec[j]);
        }
        let j: [usize; N] = std::array::from_fn(|k| (hits[k] >> 32) as usize);
        let i = std::array::from_fn(|k| (hits[k] & 0xffff_ffff) as usize);
        let b = j.map(|j| pb[j] as usize);
        let (inp, c) = self.input_packed::<L, N>(i, b, j.map(|j| psh[j]));
        // j is increasing (pair order): N disjoint records.
        let mut rest = rec;
        let mut base = 0;
        let recs: [&mut PairRecord; N] = std::array::from_fn(|k| {
            let (r, tail) =
                std::mem::take(&mut rest)[j[k] - base..].split_first_mut().expect("hit in the chunk");
            rest = tail;
            base = j[k] + 1;
            r
        });
        // A new contact (no state) starts from zero history, whatever its record holds.
        let mut hist: [Vec3; N] =
            std::array::from_fn(|k| if state[j[k]] != 0 { recs[k].hist } else { [0.0; 3] });
        let o = K::evaluate_packed(c, &inp, hist.each_mut(), self.dt);
        let (f, cr) = (unpack::<L, N>(o.force), unpack::<L, N>(cross_l(inp.normal, o.tangential)));
        let fnt = o.normal_force.to_array();
        for (k, r) in recs.into_iter().enumerate() {
            *r = PairRecord { hist: hist[k], force: f[k], normal_force: fnt[k] };
            state[j[k]] = IN_CONTACT | if o.sliding[k] { SLIDING } else { 0 };
            let v = [f[k][0], f[k][1], f[k][2], cr[k][0], cr[k][1], cr[k][2]];
            accumulate(acc, lo, i[k], b[k], v, cross);
        }
    }

    /// The kernel inputs of `N` touching pairs (`a[k]`, `b[k]`) with periodic images `shift[k]`
    /// of `b[k]`, in lanes, and their coefficients: lane by lane exactly the arithmetic of
    /// [`PassCtx::input`] (and so of the distance sweep).
    #[inline(always)]
    pub(crate) fn input_packed<L: Lanes<N>, const N: usize>(
        &self,
        a: [usize; N],
        b: [usize; N],
        shift: [u8; N],
    ) -> (PackedInput<L>, [&K; N]) {
        let (xa, xb) = (a.map(|a| &self.geo[a].0), b.map(|b| &self.geo[b].0));
        let sh = shift.map(|s| &self.shifts[s as usize]);
        let col = |x: &[&[f64; 4]; N], c: usize| L::from_array(x.map(|x| x[c]));
        let d: VL<L> = std::array::from_fn(|c| col(&xb, c) + L::from_array(sh.map(|s| s[c])) - col(&xa, c));
        let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        let (ra, rb) = (col(&xa, GEO_RADIUS), col(&xb, GEO_RADIUS));
        let rsum = ra + rb;
        let r = r2.sqrt();
        let inv = L::splat(1.0) / r;
        let n = [d[0] * inv, d[1] * inv, d[2] * inv];
        let (ka, kb) = (a.map(|a| &self.kin[a].0), b.map(|b| &self.kin[b].0));
        let kc = |x: &[&[f64; 8]; N], c: usize| L::from_array(x.map(|x| x[c]));
        let wsum: VL<L> = std::array::from_fn(|c| ra * kc(&ka, KIN_SPIN + c) + rb * kc(&kb, KIN_SPIN + c));
        let w = cross_l(wsum, n);
        let vrel: VL<L> = std::array::from_fn(|c| kc(&ka, c) - kc(&kb, c) + w[c]);
        let inp = PackedInput {
            normal: n,
            overlap: rsum - r,
            relative_velocity: vrel,
            effective_radius: ra * rb / rsum,
            effective_mass: L::splat(1.0) / (kc(&ka, KIN_INV_MASS) + kc(&kb, KIN_INV_MASS)),
        };
        let c = if self.ns == 1 {
            [&self.table[0]; N]
        } else {
            std::array::from_fn(|k| {
                &self.table[ka[k][KIN_SPECIES] as usize * self.ns + kb[k][KIN_SPECIES] as usize]
            })
        };
        (inp, c)
    }

    /// The kernel input of a touching pair (a, b) with periodic image `shift` of `b`, and
    /// its coefficients. The separation is formed with exactly the arithmetic of the distance
    /// sweep.
    #[inline(always)]
    pub(crate) fn input(&self, a: usize, b: usize, shift: u8) -> (PairInput, &K) {
        let (xa, xb) = (&self.geo[a].0, &self.geo[b].0);
        let sh = &self.shifts[shift as usize];
        let d = [xb[0] + sh[0] - xa[0], xb[1] + sh[1] - xa[1], xb[2] + sh[2] - xa[2]];
        let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        let (ra, rb) = (xa[GEO_RADIUS], xb[GEO_RADIUS]);
        let rsum = ra + rb;
        let r = r2.sqrt();
        let n = scale(d, 1.0 / r);
        let (ka, kb) = (&self.kin[a].0, &self.kin[b].0);
        let wsum = [
            ra * ka[KIN_SPIN] + rb * kb[KIN_SPIN],
            ra * ka[KIN_SPIN + 1] + rb * kb[KIN_SPIN + 1],
            ra * ka[KIN_SPIN + 2] + rb * kb[KIN_SPIN + 2],
        ];
        let vrel = add([ka[0] - kb[0], ka[1] - kb[1], ka[2] - kb[2]], cross(wsum, n));
        let inp = PairInput {
            normal: n,
            overlap: rsum - r,
            relative_velocity: vrel,
            effective_radius: ra * rb / rsum,
            effective_mass: 1.0 / (ka[KIN_INV_MASS] + kb[KIN_INV_MASS]),
        };
        let c = if self.ns == 1 {
            &self.table[0]
        } else {
            &self.table[ka[KIN_SPECIES] as usize * self.ns + kb[KIN_SPECIES] as usize]
        };
        (inp, c)
    }
}

/// Stores a pair's outputs (force on `a`, normal force, state) and returns its contribution
/// to the sums: force on `a` and n × Ft.
#[inline(always)]
pub(crate) fn store(inp: &PairInput, o: &PairOutput, state: &mut u8, rec: &mut PairRecord) -> [f64; 6] {
    let cr = cross(inp.normal, o.tangential);
    rec.force = o.force;
    rec.normal_force = o.normal_force;
    *state = IN_CONTACT | if o.sliding { SLIDING } else { 0 };
    [o.force[0], o.force[1], o.force[2], cr[0], cr[1], cr[2]]
}

/// Adds a pair's contribution `o` (force on `a`, n × Ft) to the accumulators of `a` and `b`
/// (chunk spheres from `lo`), or to the outbox when `b` is in another chunk.
#[inline(always)]
pub(crate) fn accumulate(
    acc: &mut [ForceSums],
    lo: usize,
    a: usize,
    b: usize,
    o: [f64; 6],
    outbox: &mut Vec<CrossEntry>,
) {
    let fa = &mut acc[a - lo].0;
    for c in 0..3 {
        fa[c] += o[c];
        fa[SUM_CROSS + c] += o[SUM_CROSS + c];
    }
    if let Some(fb) = acc.get_mut(b.wrapping_sub(lo)) {
        // `b` is in this chunk (b ≠ a: no sphere pairs with itself).
        let fb = &mut fb.0;
        for c in 0..3 {
            fb[c] -= o[c];
            fb[SUM_CROSS + c] += o[SUM_CROSS + c];
        }
    } else {
        outbox.push(CrossEntry { b: b as u32, v: o });
    }
}
