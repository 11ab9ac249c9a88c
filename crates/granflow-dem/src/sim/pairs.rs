//! Pair lists and their rebuilds: the Verlet pair list with its contact records, the wall
//! candidate list, the rebuild rule (displacements since the last build against the skin),
//! spatial sorting and the transfer of contact history from one list to the next.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::group::Motion;
use crate::neighbor;
use crate::vec3::{Vec3, norm2, sub};

use super::*;

/// Slots keyed by their history key, sorted.
pub(crate) type KeyedSlots = Vec<(u64, ContactSlot)>;

/// Per-pair slot written by the force pass (one writer per slot).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub(crate) struct ContactSlot {
    /// Contact history (law specific), in `a`'s frame.
    pub hist: Vec3,
    /// Force on `a`, N.
    pub force: Vec3,
    /// n × Ft, N (torque on a sphere = its radius × this). Kept for wall contacts only: the
    /// pair list does not store it (the force pass adds it to the spheres' sums directly and
    /// nothing reads it later), so pair slots carry zero.
    pub cross: Vec3,
    /// Total normal force, N.
    pub normal_force: f64,
    /// State bits.
    pub state: u8,
}

/// What the force pass keeps of a pair in contact: its history and its outputs, in one
/// 64-byte cache line, so that a contact touches one line of the pair data (the pass is bound
/// by memory traffic; separate columns cost three or four lines per contact).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(64))]
pub(crate) struct PairRecord {
    /// Contact history (law specific), in `a`'s frame.
    pub(crate) hist: Vec3,
    /// Force on `a`, N.
    pub(crate) force: Vec3,
    /// Total normal force, N.
    pub(crate) normal_force: f64,
}

/// The Verlet pair list with its per-pair outputs, as parallel columns so that the force pass
/// touches only what it needs: pairs out of contact read the geometry and their state byte
/// only; pairs in contact also their record.
#[derive(Clone, Debug, Default)]
pub(crate) struct PairList {
    pub(crate) a: Vec<u32>,
    pub(crate) b: Vec<u32>,
    pub(crate) shift: Vec<u8>,
    pub(crate) state: Vec<u8>,
    pub(crate) rec: Vec<PairRecord>,
    /// First pair of each particle as `a` (pairs are sorted by `a`); n + 1 entries.
    pub(crate) a_start: Vec<u32>,
}

impl PairList {
    pub(crate) fn len(&self) -> usize {
        self.a.len()
    }

    /// Pair `k`'s slot. A pair out of contact (state 0) has the default slot whatever its
    /// record holds: records are not cleared when a contact opens or a list is rebuilt (that
    /// cost a pass over every record), the state byte says whether one is meaningful.
    pub(crate) fn slot(&self, k: usize) -> ContactSlot {
        if self.state[k] == 0 {
            return ContactSlot::default();
        }
        let r = &self.rec[k];
        ContactSlot {
            hist: r.hist,
            force: r.force,
            cross: [0.0; 3],
            normal_force: r.normal_force,
            state: self.state[k],
        }
    }

    pub(crate) fn set_slot(&mut self, k: usize, s: &ContactSlot) {
        self.rec[k] = PairRecord { hist: s.hist, force: s.force, normal_force: s.normal_force };
        self.state[k] = s.state;
    }

    /// Marks `n` pairs out of contact, reusing the columns' memory (the records keep
    /// whatever they held: see [`PairList::slot`]).
    pub(crate) fn reset_outputs(&mut self, n: usize) {
        self.state.clear();
        self.state.resize(n, 0);
        self.rec.resize(n, PairRecord::default());
    }

    /// Index of the pair stored as (a, b), if any.
    #[inline]
    pub(crate) fn find(&self, a: u32, b: u32) -> Option<usize> {
        let (k0, k1) = (self.a_start[a as usize] as usize, self.a_start[a as usize + 1] as usize);
        self.b[k0..k1].iter().position(|&x| x == b).map(|j| k0 + j)
    }
}

#[derive(Clone, Debug, Default)]
pub(crate) struct WallCandidates {
    pub(crate) p: Vec<u32>,
    pub(crate) w: Vec<u16>,
    pub(crate) slots: Vec<ContactSlot>,
    /// First entry of each sphere (n + 1 entries; empty when there are no wall candidates).
    pub(crate) start: Vec<u32>,
}

impl Simulation {
    /// The displacements since the last build of all spheres, given those of the free ones
    /// (the spheres of prescribed groups, usually few, are added here); `None` without a valid
    /// list.
    pub(crate) fn displacements(&self, free: Displacements) -> Option<Displacements> {
        if !self.list_valid || self.ref_positions.len() != self.particles.len() {
            return None;
        }
        let p = &self.particles;
        let mut d = free;
        for (gi, g) in self.groups.iter().enumerate() {
            if g.motion == Motion::Prescribed {
                for &k in &self.group_members[gi] {
                    let k = k as usize;
                    d.add(sub(p.position[k], self.ref_positions[k]));
                }
            }
        }
        for &k in &self.member_index {
            let k = k as usize;
            d.add(sub(p.position[k], self.ref_positions[k]));
        }
        Some(d)
    }

    /// Whether the lists may miss a contact. The pair list holds every pair closer than
    /// Ra + Rb + skin at the build, so it stays complete while no pair's separation can have
    /// shrunk by the skin: |u_a − u_b| ≤ skin for the displacements u since the build. Two
    /// bounds of |u_a − u_b| are used, the list is kept while either is ≤ skin: the sum of the
    /// two largest |u| (the classic half-skin rule is its special case), and the diagonal of
    /// the box bounding all u (small when the spheres move together, as in a chute, however
    /// far). A wall candidate list stays complete while the largest |u| plus the wall's travel
    /// is ≤ skin.
    pub(crate) fn needs_rebuild(&self, disp: Option<Displacements>) -> bool {
        let Some(d) = disp else { return true };
        let skin = self.cfg.skin;
        let wmax = self
            .walls
            .iter()
            .zip(&self.wall_ref_points)
            .map(|(w, r)| norm2(sub(w.reference_point(), *r)).sqrt())
            .fold(0.0, f64::max);
        let largest = d.top[0].sqrt();
        if !self.walls.is_empty() && largest + wmax > skin {
            return true;
        }
        let pairs_by_top2 = largest + d.top[1].sqrt();
        let pairs_by_box = norm2(sub(d.hi, d.lo)).sqrt();
        pairs_by_top2 > skin && pairs_by_box > skin
    }

    /// Wraps, optionally re-sorts, and rebuilds the pair and wall lists, carrying the history.
    pub(crate) fn rebuild(&mut self, allow_sort: bool) {
        let domain = self.cfg.domain;
        self.particles.position.par_iter_mut().for_each(|x| *x = domain.wrap(*x));
        self.wrap_bodies();
        // Contact history of the old lists, taken before any re-sort changes the indices.
        let mut live = self.live_pairs();
        let walls_old = self.take_wall_history();
        if allow_sort && self.cfg.sort_interval > 0 {
            self.rebuilds_since_sort += 1;
            // Sort at the very first build too: input files often list spheres in no spatial order.
            if self.rebuilds_since_sort >= self.cfg.sort_interval || self.rebuilds == 0 {
                self.rebuilds_since_sort = 0;
                let order = self.spatial_sort();
                let mut inv = vec![0u32; order.len()];
                for (k, &o) in order.iter().enumerate() {
                    inv[o as usize] = k as u32;
                }
                for e in &mut live {
                    e.0 = inv[e.0 as usize];
                    e.1 = inv[e.1 as usize];
                }
            }
        }
        // The old list becomes the spare (read below for the history); the new one is built
        // in the spare's buffers, so that a rebuild allocates (and page-faults) nothing.
        std::mem::swap(&mut self.pairs, &mut self.spare);
        let mut positions = std::mem::take(&mut self.ref_positions);
        positions.clone_from(&self.particles.position);
        self.build_lists(&positions);
        self.transfer_pair_history(&live);
        self.apply_wall_history(&walls_old);
        self.ref_positions = positions;
        self.wall_ref_points = self.walls.iter().map(|w| w.reference_point()).collect();
        self.list_valid = true;
        self.rebuilds += 1;
    }

    /// Re-sorts the columns along a Morton curve; returns `order` (new index k held old index
    /// `order[k]`).
    pub(crate) fn spatial_sort(&mut self) -> Vec<u32> {
        let rmax = self.particles.radius.iter().cloned().fold(0.0, f64::max);
        let grid =
            neighbor::CellGrid::new(&self.cfg.domain, &self.particles.position, 2.0 * rmax + self.cfg.skin);
        let keys: Vec<u64> = self.particles.position.iter().map(|x| grid.morton_key(x)).collect();
        let mut order: Vec<u32> = (0..keys.len() as u32).collect();
        order.sort_by_key(|&k| keys[k as usize]); // stable: ties keep index order
        self.particles.permute(&order);
        self.refresh_group_tables();
        self.sort_bodies_by_members();
        order
    }

    /// The live pairs of the current list (those with a state: in contact at the last force
    /// pass) as (a, b, pair index), in pair order.
    pub(crate) fn live_pairs(&self) -> Vec<(u32, u32, u32)> {
        let pl = &self.pairs;
        (0..pl.len()).filter(|&k| pl.state[k] != 0).map(|k| (pl.a[k], pl.b[k], k as u32)).collect()
    }

    /// The live wall contacts keyed by (sphere id, wall index), sorted.
    pub(crate) fn take_wall_history(&self) -> KeyedSlots {
        let ids = &self.particles.id;
        let mut wh: Vec<(u64, ContactSlot)> = self
            .wall_pairs
            .p
            .iter()
            .zip(&self.wall_pairs.w)
            .zip(&self.wall_pairs.slots)
            .filter(|(_, s)| s.state & IN_CONTACT != 0 || s.hist != [0.0; 3])
            .map(|((&p, &w), s)| (pair_key(ids[p as usize], w as u32), *s))
            .collect();
        wh.sort_unstable_by_key(|e| e.0);
        wh
    }

    /// Carries the slots of the old list's live pairs (`self.spare`; `live` holds their
    /// current indices and old pair index) to the same unordered pairs of the new list,
    /// flipped when the new list stores the pair the other way round. Only the live pairs are
    /// looked up (a fifth of the list), each among the few pairs of one sphere.
    pub(crate) fn transfer_pair_history(&mut self, live: &[(u32, u32, u32)]) {
        let (new, old) = (&mut self.pairs, &self.spare);
        for &(a, b, k) in live {
            let s = old.slot(k as usize);
            if let Some(j) = new.find(a, b) {
                new.set_slot(j, &s);
            } else if let Some(j) = new.find(b, a) {
                new.set_slot(j, &s.flipped());
            }
        }
    }

    pub(crate) fn apply_wall_history(&mut self, wh: &[(u64, ContactSlot)]) {
        let ids = &self.particles.id;
        for k in 0..self.wall_pairs.p.len() {
            let key = pair_key(ids[self.wall_pairs.p[k] as usize], self.wall_pairs.w[k] as u32);
            if let Ok(pos) = wh.binary_search_by_key(&key, |e| e.0) {
                self.wall_pairs.slots[k] = wh[pos].1;
            }
        }
    }

    pub(crate) fn build_lists(&mut self, positions: &[Vec3]) {
        let p = &self.particles;
        let pl = &mut self.pairs;
        // The search fills the list's own columns (their capacity is reused).
        let mut found = neighbor::PairColumns {
            a: std::mem::take(&mut pl.a),
            b: std::mem::take(&mut pl.b),
            shift: std::mem::take(&mut pl.shift),
        };
        neighbor::find_pairs_into(
            &self.cfg.domain,
            positions,
            &p.radius,
            &self.free,
            self.cfg.skin,
            &mut found,
        );
        pl.a = found.a;
        pl.b = found.b;
        pl.shift = found.shift;
        if !self.bodies.is_empty() {
            // Members of one clump never interact: drop their pairs (in place, order kept).
            let body = &p.body;
            let mut w = 0;
            for r in 0..pl.a.len() {
                let (a, b) = (pl.a[r] as usize, pl.b[r] as usize);
                if body[a] != body[b] {
                    pl.a[w] = pl.a[r];
                    pl.b[w] = pl.b[r];
                    pl.shift[w] = pl.shift[r];
                    w += 1;
                }
            }
            pl.a.truncate(w);
            pl.b.truncate(w);
            pl.shift.truncate(w);
        }
        pl.reset_outputs(pl.a.len());
        neighbor::pair_starts_into(p.len(), &pl.a, &mut pl.a_start);
        // Wall candidates: centre within R + skin of the wall (particle order, then wall order).
        let wl = &mut self.wall_pairs;
        wl.p.clear();
        wl.w.clear();
        for (k, x) in positions.iter().enumerate() {
            if !self.free[k] {
                continue;
            }
            for (wi, w) in self.walls.iter().enumerate() {
                let d = w.gap(*x).distance;
                if d < p.radius[k] + self.cfg.skin {
                    wl.p.push(k as u32);
                    wl.w.push(wi as u16);
                }
            }
        }
        wl.slots = vec![ContactSlot::default(); wl.p.len()];
        wl.start.clear();
        if !wl.p.is_empty() {
            wl.start.resize(p.len() + 1, 0);
            for &i in &wl.p {
                wl.start[i as usize + 1] += 1;
            }
            for k in 0..p.len() {
                wl.start[k + 1] += wl.start[k];
            }
        }
    }
}

/// Summary of the displacements u of a set of spheres since the last list build.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Displacements {
    /// The two largest |u|², largest first.
    pub(crate) top: [f64; 2],
    /// Componentwise minimum and maximum of u.
    pub(crate) lo: Vec3,
    pub(crate) hi: Vec3,
}

impl Default for Displacements {
    fn default() -> Self {
        Self { top: [0.0; 2], lo: [f64::INFINITY; 3], hi: [f64::NEG_INFINITY; 3] }
    }
}

impl Displacements {
    #[inline(always)]
    pub(crate) fn add(&mut self, u: Vec3) {
        let u2 = norm2(u);
        if u2 > self.top[1] {
            if u2 > self.top[0] {
                self.top = [u2, self.top[0]];
            } else {
                self.top[1] = u2;
            }
        }
        for ((lo, hi), &x) in self.lo.iter_mut().zip(&mut self.hi).zip(&u) {
            *lo = lo.min(x);
            *hi = hi.max(x);
        }
    }

    /// The summary of the union (independent of how the set was split).
    pub(crate) fn merge(a: Displacements, b: Displacements) -> Displacements {
        let top = [a.top[0].max(b.top[0]), a.top[0].min(b.top[0]).max(a.top[1].max(b.top[1]))];
        let mut lo = a.lo;
        let mut hi = a.hi;
        for c in 0..3 {
            lo[c] = lo[c].min(b.lo[c]);
            hi[c] = hi[c].max(b.hi[c]);
        }
        Displacements { top, lo, hi }
    }
}

impl ContactSlot {
    /// The same contact seen from the other sphere: history and force change sign; n × Ft
    /// does not (both factors change sign); the normal force magnitude does not.
    pub(crate) fn flipped(mut self) -> Self {
        self.hist = [-self.hist[0], -self.hist[1], -self.hist[2]];
        self.force = [-self.force[0], -self.force[1], -self.force[2]];
        self
    }
}

/// History key of an ordered pair of stable ids (or of a sphere id and a wall index).
#[inline]
pub(crate) fn pair_key(a: u32, b: u32) -> u64 {
    ((a as u64) << 32) | b as u64
}
