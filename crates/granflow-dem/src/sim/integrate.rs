//! Time integration (velocity Verlet): the first half kick and drift of free spheres, the
//! rigid motion of prescribed groups, the second half kick fused with the force gather, and
//! the parallel split of column loops.

use crate::group::Motion;
use crate::vec3::{Vec3, add, axpy, cross, norm2, rotate, scale, sub};

use super::*;

impl Simulation {
    pub(crate) fn move_prescribed(&mut self, dt: f64) {
        let domain = self.cfg.domain;
        for (gi, g) in self.groups.iter_mut().enumerate() {
            if g.motion != Motion::Prescribed {
                continue;
            }
            let v = g.velocity;
            let om = g.angular_velocity;
            if norm2(v) == 0.0
                && norm2(om) == 0.0
                && self.group_members[gi].iter().all(|&k| {
                    let k = k as usize;
                    self.particles.velocity[k] == [0.0; 3] && self.particles.spin[k] == [0.0; 3]
                })
            {
                // At rest and already at rest: nothing moves, the hot copies are current.
                continue;
            }
            let rotating = norm2(om) > 0.0;
            let c_old = g.center;
            g.center = axpy(g.center, dt, v);
            let p = &mut self.particles;
            for &k in &self.group_members[gi] {
                let k = k as usize;
                if rotating {
                    let arm = domain.minimum_image(sub(p.position[k], c_old));
                    let arm_new = rotate(arm, scale(om, dt));
                    p.position[k] = add(p.position[k], add(sub(arm_new, arm), scale(v, dt)));
                    p.velocity[k] = add(v, cross(om, arm_new));
                } else {
                    p.position[k] = axpy(p.position[k], dt, v);
                    p.velocity[k] = v;
                }
                p.spin[k] = om;
                let x = p.position[k];
                let u = p.velocity[k];
                self.geo[k] = PackedGeometry([x[0], x[1], x[2], p.radius[k]]);
                self.kin[k] =
                    PackedKinematics([u[0], u[1], u[2], om[0], om[1], om[2], 0.0, p.species[k] as f64]);
            }
        }
    }
}

/// Half kick of one free sphere (velocity Verlet): v += h (F/m + g), ω += h T/I.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn half_kick(v: &mut Vec3, w: &mut Vec3, f: Vec3, t: Vec3, im: f64, ii: f64, h: f64, g: Vec3) {
    *v = [v[0] + h * (f[0] * im + g[0]), v[1] + h * (f[1] * im + g[1]), v[2] + h * (f[2] * im + g[2])];
    *w = axpy(*w, h * ii, t);
}

/// A set of column slices over one contiguous range of particles (or pairs) that can be cut
/// in two, for splitting a loop over rayon's threads without allocating.
pub(crate) trait Split: Sized + Send {
    fn len(&self) -> usize;
    fn split_at(self, mid: usize) -> (Self, Self);
}

/// Runs `f` on `s`, cut into halves down to pieces of about `min` elements and run in
/// parallel; `join` combines the results (it must not depend on how `s` was cut, e.g. a
/// maximum or nothing). With one thread, one call on the whole range.
pub(crate) fn par_split<S: Split, R: Send>(
    s: S,
    min: usize,
    f: &(impl Fn(S) -> R + Sync),
    join: fn(R, R) -> R,
) -> R {
    if s.len() <= min || rayon::current_num_threads() == 1 {
        return f(s);
    }
    let mid = s.len() / 2;
    let (l, r) = s.split_at(mid);
    let (a, b) = rayon::join(|| par_split(l, min, f, join), || par_split(r, min, f, join));
    join(a, b)
}

/// What the first half kick and the drift touch.
pub(crate) struct DriftCols<'a> {
    pub(crate) v: &'a mut [Vec3],
    pub(crate) w: &'a mut [Vec3],
    pub(crate) x: &'a mut [Vec3],
    pub(crate) f: &'a [Vec3],
    pub(crate) t: &'a [Vec3],
    pub(crate) im: &'a [f64],
    pub(crate) ii: &'a [f64],
    pub(crate) free: &'a [bool],
    pub(crate) geo: &'a mut [PackedGeometry],
    pub(crate) kin: &'a mut [PackedKinematics],
    /// Positions at the last list build (`None`: no valid list).
    pub(crate) refs: Option<&'a [Vec3]>,
}

impl Split for DriftCols<'_> {
    fn len(&self) -> usize {
        self.v.len()
    }

    fn split_at(self, mid: usize) -> (Self, Self) {
        let (v0, v1) = self.v.split_at_mut(mid);
        let (w0, w1) = self.w.split_at_mut(mid);
        let (x0, x1) = self.x.split_at_mut(mid);
        let (f0, f1) = self.f.split_at(mid);
        let (t0, t1) = self.t.split_at(mid);
        let (m0, m1) = self.im.split_at(mid);
        let (i0, i1) = self.ii.split_at(mid);
        let (r0, r1) = self.free.split_at(mid);
        let (g0, g1) = self.geo.split_at_mut(mid);
        let (k0, k1) = self.kin.split_at_mut(mid);
        let (e0, e1) = match self.refs {
            Some(r) => {
                let (a, b) = r.split_at(mid);
                (Some(a), Some(b))
            }
            None => (None, None),
        };
        (
            DriftCols {
                v: v0,
                w: w0,
                x: x0,
                f: f0,
                t: t0,
                im: m0,
                ii: i0,
                free: r0,
                geo: g0,
                kin: k0,
                refs: e0,
            },
            DriftCols {
                v: v1,
                w: w1,
                x: x1,
                f: f1,
                t: t1,
                im: m1,
                ii: i1,
                free: r1,
                geo: g1,
                kin: k1,
                refs: e1,
            },
        )
    }
}

impl DriftCols<'_> {
    /// Half kick and drift of the free spheres, refreshing their hot copies; returns their
    /// displacements since the last build (none without a valid list).
    pub(crate) fn run(self, h: f64, dt: f64, g: Vec3) -> Displacements {
        let n = self.v.len();
        let (x, w, f, t, im, ii) = (self.x, self.w, self.f, self.t, self.im, self.ii);
        let (free, geo, kin) = (self.free, self.geo, self.kin);
        assert!(x.len() == n && w.len() == n && f.len() == n && t.len() == n && im.len() == n);
        assert!(ii.len() == n && free.len() == n && geo.len() == n && kin.len() == n);
        let mut disp = Displacements::default();
        for (k, v) in self.v.iter_mut().enumerate() {
            if !free[k] {
                continue;
            }
            half_kick(v, &mut w[k], f[k], t[k], im[k], ii[k], h, g);
            let xk = axpy(x[k], dt, *v);
            x[k] = xk;
            let ge = &mut geo[k].0;
            ge[0] = xk[0];
            ge[1] = xk[1];
            ge[2] = xk[2];
            let ki = &mut kin[k].0;
            ki[..3].copy_from_slice(v);
            ki[3..6].copy_from_slice(&w[k]);
            if let Some(r) = self.refs {
                disp.add(sub(xk, r[k]));
            }
        }
        disp
    }
}

/// What the last phase of the force pass touches (spheres `lo ..`).
pub(crate) struct FinishCols<'a> {
    pub(crate) force: &'a mut [Vec3],
    pub(crate) torque: &'a mut [Vec3],
    pub(crate) v: &'a mut [Vec3],
    pub(crate) w: &'a mut [Vec3],
    pub(crate) acc: &'a [ForceSums],
    pub(crate) radius: &'a [f64],
    pub(crate) im: &'a [f64],
    pub(crate) ii: &'a [f64],
    pub(crate) free: &'a [bool],
    pub(crate) lo: usize,
}

/// The wall contacts of each sphere (a CSR over the wall list, which is in sphere order).
pub(crate) struct WallSums<'a> {
    pub(crate) start: &'a [u32],
    pub(crate) slots: &'a [ContactSlot],
}

impl Split for FinishCols<'_> {
    fn len(&self) -> usize {
        self.force.len()
    }

    fn split_at(self, mid: usize) -> (Self, Self) {
        let (f0, f1) = self.force.split_at_mut(mid);
        let (t0, t1) = self.torque.split_at_mut(mid);
        let (v0, v1) = self.v.split_at_mut(mid);
        let (w0, w1) = self.w.split_at_mut(mid);
        let (a0, a1) = self.acc.split_at(mid);
        let (r0, r1) = self.radius.split_at(mid);
        let (m0, m1) = self.im.split_at(mid);
        let (i0, i1) = self.ii.split_at(mid);
        let (e0, e1) = self.free.split_at(mid);
        let lo = self.lo;
        (
            FinishCols {
                force: f0,
                torque: t0,
                v: v0,
                w: w0,
                acc: a0,
                radius: r0,
                im: m0,
                ii: i0,
                free: e0,
                lo,
            },
            FinishCols {
                force: f1,
                torque: t1,
                v: v1,
                w: w1,
                acc: a1,
                radius: r1,
                im: m1,
                ii: i1,
                free: e1,
                lo: lo + mid,
            },
        )
    }
}

impl FinishCols<'_> {
    pub(crate) fn run(self, walls: &WallSums<'_>, kick: Option<(f64, Vec3)>) {
        let n = self.force.len();
        let (torque, v, w, acc, radius) = (self.torque, self.v, self.w, self.acc, self.radius);
        let (im, ii, free) = (self.im, self.ii, self.free);
        assert!(torque.len() == n && v.len() == n && w.len() == n && acc.len() == n && radius.len() == n);
        assert!(im.len() == n && ii.len() == n && free.len() == n);
        for (k, f) in self.force.iter_mut().enumerate() {
            let a = &acc[k].0;
            let mut fk = [a[0], a[1], a[2]];
            let mut tk = scale([a[SUM_CROSS], a[SUM_CROSS + 1], a[SUM_CROSS + 2]], radius[k]);
            if !walls.start.is_empty() {
                let i = self.lo + k;
                for s in &walls.slots[walls.start[i] as usize..walls.start[i + 1] as usize] {
                    if s.state & IN_CONTACT != 0 {
                        fk = add(fk, s.force);
                        tk = axpy(tk, radius[k], s.cross);
                    }
                }
            }
            *f = fk;
            torque[k] = tk;
            if let Some((h, g)) = kick
                && free[k]
            {
                half_kick(&mut v[k], &mut w[k], fk, tk, im[k], ii[k], h, g);
            }
        }
    }
}
