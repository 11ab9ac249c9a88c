//! Wall time of each pass of [`Simulation::step`](crate::Simulation::step) and its work items,
//! with the floating-point operations and bytes each item costs: the data of the roofline in
//! `docs/dem.md` ("Roofline").
//!
//! The clocks exist only with the cargo feature `pass-timing` (`granflow dem bench` built with
//! it reports them); without it the timed wrapper is the bare call and [`take`] returns `None`, so the
//! default engine carries no timer in its loops. With the feature the clock is read twice per
//! pass per step and twice per force-pass chunk and sweep (about 10⁻³ of the step's time on the
//! chute); the totals are process-wide (one run at a time is what the bench does), summed over
//! threads (with several threads a sweep's total is CPU time, not wall time).
//!
//! Operation counts: the contact input and kernel are counted by running their lane code
//! (`PassCtx::input_packed`, `PackedKernel::evaluate_packed`) on one contact with a lane type
//! that counts each operation ([`contact_operations`]), so the count follows the code; the
//! other passes are small loops counted by hand below, each next to its loop's description.
//! Every add, subtract, multiply, divide and square root counts one flop (the roofline
//! convention; a division or square root costs 4–13 cycles of one pipe, an add one).
//! Comparisons, selects, max(0) and |x| are counted apart (`other`), not as flops.

#[cfg(feature = "pass-timing")]
use std::sync::atomic::{AtomicU64, Ordering::Relaxed};

/// A timed part of the step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pass {
    /// First half kick and drift of the spheres (and clumps, prescribed groups, walls), with the
    /// displacement bound since the last neighbour build; item: a sphere.
    KickDrift,
    /// Neighbour-list rebuild (re-sort, cell search, history transfer, hot copies); item: a rebuild.
    Rebuild,
    /// Force pass, sweep 1: the distance check of every listed pair; item: a listed pair.
    DistanceSweep,
    /// Force pass, sweep 2: input, contact law and sums of the touching pairs; item: a contact.
    ContactSweep,
    /// Force pass, the rest: cross-chunk sums, wall contacts, per-sphere totals and the second
    /// half kick, clump sums; item: a sphere.
    Finish,
}

/// The passes in step order.
pub const PASSES: [Pass; 5] =
    [Pass::KickDrift, Pass::Rebuild, Pass::DistanceSweep, Pass::ContactSweep, Pass::Finish];

impl Pass {
    /// Its name in reports.
    pub fn name(self) -> &'static str {
        match self {
            Pass::KickDrift => "kick-drift",
            Pass::Rebuild => "rebuild",
            Pass::DistanceSweep => "distance-sweep",
            Pass::ContactSweep => "contact-sweep",
            Pass::Finish => "finish",
        }
    }

    /// What one item of the pass is.
    pub fn item(self) -> &'static str {
        match self {
            Pass::KickDrift | Pass::Finish => "sphere",
            Pass::Rebuild => "rebuild",
            Pass::DistanceSweep => "listed pair",
            Pass::ContactSweep => "contact",
        }
    }
}

#[cfg(feature = "pass-timing")]
static NANOS: [AtomicU64; 5] = [const { AtomicU64::new(0) }; 5];
#[cfg(feature = "pass-timing")]
static ITEMS: [AtomicU64; 5] = [const { AtomicU64::new(0) }; 5];

/// Runs `f` as (part of) `pass` doing `items` items: with the feature `pass-timing` its wall
/// time and items are added to the pass's totals; without it, just `f()`.
#[inline(always)]
pub(crate) fn timed<R>(pass: Pass, items: usize, f: impl FnOnce() -> R) -> R {
    let clock = Stopwatch::start();
    let r = f();
    clock.stop(pass, items);
    r
}

/// A started clock of one pass (a zero-sized no-op without the feature `pass-timing`), for
/// code where a closure for [`timed`] would borrow too much.
pub(crate) struct Stopwatch {
    #[cfg(feature = "pass-timing")]
    t0: std::time::Instant,
}

impl Stopwatch {
    /// Starts the clock.
    #[inline(always)]
    pub(crate) fn start() -> Self {
        Stopwatch {
            #[cfg(feature = "pass-timing")]
            t0: std::time::Instant::now(),
        }
    }

    /// Adds the time since `start` and `items` to the totals of `pass`.
    #[inline(always)]
    pub(crate) fn stop(self, pass: Pass, items: usize) {
        #[cfg(feature = "pass-timing")]
        {
            let ns = u64::try_from(self.t0.elapsed().as_nanos()).unwrap_or(u64::MAX);
            NANOS[pass as usize].fetch_add(ns, Relaxed);
            ITEMS[pass as usize].fetch_add(items as u64, Relaxed);
        }
        #[cfg(not(feature = "pass-timing"))]
        let _ = (pass, items);
    }
}

/// One pass's totals since the last [`take`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PassTotal {
    /// The pass.
    pub pass: Pass,
    /// Its time in seconds (summed over threads).
    pub seconds: f64,
    /// Its items.
    pub items: u64,
}

/// The totals of every pass since the previous call (and resets them), or `None` when the
/// engine was built without the feature `pass-timing`.
pub fn take() -> Option<Vec<PassTotal>> {
    #[cfg(feature = "pass-timing")]
    {
        Some(
            PASSES
                .iter()
                .map(|&p| PassTotal {
                    pass: p,
                    seconds: NANOS[p as usize].swap(0, Relaxed) as f64 * 1e-9,
                    items: ITEMS[p as usize].swap(0, Relaxed),
                })
                .collect(),
        )
    }
    #[cfg(not(feature = "pass-timing"))]
    None
}

/// Floating-point operations of one item, by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Operations {
    /// Adds and subtracts (a negation counts here too).
    pub add: u64,
    /// Multiplies.
    pub mul: u64,
    /// Divides.
    pub div: u64,
    /// Square roots.
    pub sqrt: u64,
    /// Comparisons, selects, max(0), |x| and mask ors (not flops).
    pub other: u64,
}

impl Operations {
    /// The flops: add + mul + div + sqrt.
    pub fn flops(&self) -> u64 {
        self.add + self.mul + self.div + self.sqrt
    }
}

/// What one item of a pass costs: operations and the bytes it moves.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct PassCost {
    /// The pass.
    #[serde(serialize_with = "pass_name")]
    pub pass: Pass,
    /// Its operations per item.
    pub operations: Operations,
    /// Bytes read or written per item from arrays swept in order (each byte counted once per
    /// pass: the least traffic the pass can have when its arrays do not stay in cache).
    pub streamed_bytes: f64,
    /// Bytes per item gathered from records at random places (a partner's position, kinematics
    /// or sums), counted as the record's size; whether they come from cache or memory depends
    /// on the working set.
    pub gathered_bytes: f64,
}

fn pass_name<S: serde::Serializer>(p: &Pass, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(p.name())
}

/// The cost per item of each timed pass of a sphere-only step (no walls, no clumps) with the
/// contact law `hertz` (Hertz-Mindlin PFC form) or else Hooke, as written in the engine today.
/// The rebuild is left out (its work is a cell search whose cost per rebuild is not a fixed
/// count; the roofline shows it by its time alone).
pub fn sphere_step_costs(hertz: bool) -> Vec<PassCost> {
    // Kick + drift per sphere (`DriftCols::run`, `half_kick`): v += h·(f·m⁻¹ + g) is 3 mul +
    // 3 mul + 3 add + 3 add... counted as written: a = f·im (3 mul), a + g (3 add), v + h·a
    // (3 mul, 3 add); ω += h·t·I⁻¹ (6 mul, 3 add); x += dt·v (3 mul, 3 add); the displacement
    // bound d = x − x_ref (3 sub), |d|² (3 mul, 2 add) and the two-largest test (2 compares).
    let kick_drift =
        Operations { add: 3 + 3 + 3 + 3 + 3 + 2, mul: 3 + 3 + 6 + 3 + 3, div: 0, sqrt: 0, other: 2 };
    // Streams per sphere: reads v, ω, x, f, t (5 × 24 B), m⁻¹, I⁻¹ (16 B), the free flag (1 B),
    // x_ref (24 B); writes v, ω, x (72 B) and the hot copies (geometry 32 B, kinematics 64 B).
    let kick_drift_bytes = 5.0 * 24.0 + 16.0 + 1.0 + 24.0 + 72.0 + 32.0 + 64.0;
    // Distance sweep per listed pair (`PassCtx::distance_sweep`): d = x_b + s − x_a (3 add,
    // 3 sub), r_a + r_b (1 add), |d|² (3 mul, 2 add), (r_a + r_b)² (1 mul), the compare.
    let distance = Operations { add: 3 + 3 + 1 + 2, mul: 3 + 1, div: 0, sqrt: 0, other: 1 };
    // Streams per pair: a, b (2 × 4 B), the shift byte, the state byte read and written (2 B),
    // the hit written (8 B); gathered: the partner's geometry record (32 B; a's is reused).
    let distance_bytes = 8.0 + 1.0 + 2.0 + 8.0;
    let contact = contact_operations(hertz);
    // Streams per contact: its hit (8 B), b and shift (5 B), state r/w (2 B), its 64-byte
    // record read and written (128 B); gathered: the partner's geometry (32 B), kinematics
    // (64 B) and sums (48 B, read and written: 96 B).
    let contact_bytes = 8.0 + 5.0 + 2.0 + 128.0;
    // Finish per sphere (`FinishCols::run`, no walls): f = Σf (copy), t = r·(Σ n × Ft) (3 mul),
    // second half kick as the first (v: 3 mul + 3 add + 3 mul + 3 add; ω: 6 mul + 3 add), plus
    // zeroing the chunk's sums in the force pass. Streams: sums (48 B read, 48 B zeroed), r,
    // m⁻¹, I⁻¹ (24 B), the free flag, f, t written (48 B), v, ω read and written (96 B).
    let finish = Operations { add: 3 + 3 + 3, mul: 3 + 3 + 3 + 6, div: 0, sqrt: 0, other: 0 };
    let finish_bytes = 48.0 + 48.0 + 24.0 + 1.0 + 48.0 + 96.0;
    vec![
        PassCost {
            pass: Pass::KickDrift,
            operations: kick_drift,
            streamed_bytes: kick_drift_bytes,
            gathered_bytes: 0.0,
        },
        PassCost {
            pass: Pass::DistanceSweep,
            operations: distance,
            streamed_bytes: distance_bytes,
            gathered_bytes: 32.0,
        },
        PassCost {
            pass: Pass::ContactSweep,
            operations: contact,
            streamed_bytes: contact_bytes,
            gathered_bytes: 32.0 + 64.0 + 96.0,
        },
        PassCost {
            pass: Pass::Finish,
            operations: finish,
            streamed_bytes: finish_bytes,
            gathered_bytes: 0.0,
        },
    ]
}

/// The operations of one contact of the contact sweep: the kernel input (separation, normal,
/// relative velocity, effective radius and mass; `PassCtx::input_packed`) and the contact law
/// (`PackedKernel::evaluate_packed`, Hertz-Mindlin PFC form or Hooke), counted by running both
/// on one touching pair with a counting lane type, plus n × Ft and the sums of the pair into
/// both spheres (3 × 2 mul + 3 add for the cross product, 12 adds), counted by hand. The lane
/// code evaluates both sides of every branch of the scalar law (and keeps one by a select), so
/// this is what the engine executes, a little more than the scalar law's arithmetic.
pub fn contact_operations(hertz: bool) -> Operations {
    let mut ops = counting::count_contact(hertz);
    ops.mul += 6;
    ops.add += 3 + 12;
    ops
}

/// A lane type that counts its operations (one lane), to count the lane code of the force pass.
mod counting {
    use std::cell::Cell;
    use std::ops::{Add, Div, Mul, Neg, Sub};

    use super::Operations;
    use crate::contact::{ContactModel, HertzDamping, LawTable, PackedKernel};
    use crate::lanes::Lanes;
    use crate::material::{Material, Mixing};
    use crate::sim::force::PassCtx;
    use crate::sim::layout::{PackedGeometry, PackedKinematics};

    thread_local! {
        static OPS: Cell<Operations> = const { Cell::new(Operations { add: 0, mul: 0, div: 0, sqrt: 0, other: 0 }) };
    }

    /// An operation's kind.
    #[derive(Clone, Copy)]
    enum Op {
        Add,
        Mul,
        Div,
        Sqrt,
        Other,
    }

    /// Counts one operation of kind `op`.
    fn bump(op: Op) {
        OPS.with(|c| {
            let mut o = c.get();
            let n = match op {
                Op::Add => &mut o.add,
                Op::Mul => &mut o.mul,
                Op::Div => &mut o.div,
                Op::Sqrt => &mut o.sqrt,
                Op::Other => &mut o.other,
            };
            *n += 1;
            c.set(o);
        });
    }

    /// One f64 lane whose operations are counted.
    #[derive(Clone, Copy, Debug)]
    pub(super) struct Counted(f64);

    impl Add for Counted {
        type Output = Counted;
        fn add(self, o: Counted) -> Counted {
            bump(Op::Add);
            Counted(self.0 + o.0)
        }
    }
    impl Sub for Counted {
        type Output = Counted;
        fn sub(self, o: Counted) -> Counted {
            bump(Op::Add);
            Counted(self.0 - o.0)
        }
    }
    impl Mul for Counted {
        type Output = Counted;
        fn mul(self, o: Counted) -> Counted {
            bump(Op::Mul);
            Counted(self.0 * o.0)
        }
    }
    impl Div for Counted {
        type Output = Counted;
        fn div(self, o: Counted) -> Counted {
            bump(Op::Div);
            Counted(self.0 / o.0)
        }
    }
    impl Neg for Counted {
        type Output = Counted;
        fn neg(self) -> Counted {
            bump(Op::Add);
            Counted(-self.0)
        }
    }

    impl Lanes<1> for Counted {
        type Mask = bool;
        fn from_array(a: [f64; 1]) -> Self {
            Counted(a[0])
        }
        fn splat(a: f64) -> Self {
            Counted(a)
        }
        fn to_array(self) -> [f64; 1] {
            [self.0]
        }
        fn sqrt(self) -> Self {
            bump(Op::Sqrt);
            Counted(self.0.sqrt())
        }
        fn max0(self) -> Self {
            bump(Op::Other);
            Counted(self.0.max(0.0))
        }
        fn abs(self) -> Self {
            bump(Op::Other);
            Counted(self.0.abs())
        }
        fn gt(self, o: Self) -> bool {
            bump(Op::Other);
            self.0 > o.0
        }
        fn eq(self, o: Self) -> bool {
            bump(Op::Other);
            self.0 == o.0
        }
        fn select(m: bool, a: Self, b: Self) -> Self {
            bump(Op::Other);
            if m { a } else { b }
        }
        fn or(a: bool, b: bool) -> bool {
            bump(Op::Other);
            a || b
        }
        fn mask_to_array(m: bool) -> [bool; 1] {
            [m]
        }
    }

    /// Counts the input and law of one touching pair of 5 mm Table 3.1 spheres.
    pub(super) fn count_contact(hertz: bool) -> Operations {
        let model = if hertz {
            ContactModel::HertzMindlin { damping: HertzDamping::Pfc, mixing: Mixing::Pfc }
        } else {
            ContactModel::Hooke(crate::problems::lammps_chute_law())
        };
        let material = Material::thesis_table_3_1();
        let law = LawTable::build(&model, &[material], &[]).expect("the thesis material");
        let mut geo = [PackedGeometry::default(); 2];
        let mut kin = [PackedKinematics::default(); 2];
        let r = 0.0025;
        geo[0].0 = [0.0, 0.0, 0.0, r];
        geo[1].0 = [2.0 * r - 1e-6, 1e-4, 0.0, r];
        let m = material.density * 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        kin[0].0 = [0.1, 0.0, 0.02, 1.0, 0.0, 0.0, 1.0 / m, 0.0];
        kin[1].0 = [-0.1, 0.01, 0.0, 0.0, 2.0, 0.0, 1.0 / m, 0.0];
        match &law {
            LawTable::Hertz { pairs, .. } => run(pairs, &geo, &kin),
            LawTable::Hooke { pairs, .. } => run(pairs, &geo, &kin),
        }
    }

    /// Counts `input_packed` and `evaluate_packed` of the pair (0, 1) of `geo`, `kin`.
    fn run<K: PackedKernel>(table: &[K], geo: &[PackedGeometry], kin: &[PackedKinematics]) -> Operations {
        OPS.with(|c| c.set(Operations::default()));
        let zero = [0u32; 2];
        let ctx = PassCtx {
            geo,
            kin,
            table,
            ns: 1,
            dt: 1e-6,
            shifts: [[0.0; 3]; 27],
            pa: &zero,
            pb: &zero,
            psh: &[0u8; 2],
            a_start: &zero,
        };
        let (inp, c) = ctx.input_packed::<Counted, 1>([0], [1], [0]);
        let mut hist = [1e-3, 2e-4, 0.0];
        let _ = K::evaluate_packed::<Counted, 1>(c, &inp, [&mut hist], 1e-6);
        OPS.with(|c| c.get())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_counted_contact_has_the_square_roots_and_divisions_of_the_code() {
        // Hertz-Mindlin (lane form): input r = √r² and 1/r, the effective mass 1/(…), the
        // effective radius ra·rb/rsum (3 divisions, 1 root); the law √(R*δ), √(m* a),
        // √(old²/new²) with its division, √(fs²) and limit/|fs| (3 + 1 = 4 roots, 2 divisions).
        let h = contact_operations(true);
        assert_eq!((h.sqrt, h.div), (5, 5), "{h:?}");
        let k = contact_operations(false);
        assert!(k.flops() > 40 && k.flops() < h.flops() + 40, "{k:?}");
    }
}
