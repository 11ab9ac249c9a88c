//! Contact laws, the same law for particle–particle and particle–wall contacts. Each law is one
//! fused kernel that computes the normal, damping and tangential forces together (docs/dem.md
//! describes the three parts separately, as LAMMPS GRANULAR splits them; in the code they are
//! not separate, composable pieces).
//!
//! * [`hertz`]: Hertz-Mindlin in the PFC3D form of thesis Eq. 3.1–3.2 with either the PFC viscous
//!   damping of Eq. 3.3 or a damping calibrated so that a binary collision delivers the target
//!   restitution ([`calibration`]).
//! * [`hooke`]: linear spring-dashpot with tangential history, LAMMPS `pair gran/hooke/history`.
//!
//! Kernels are pure functions of a [`PairInput`] and the contact's history vector; the force
//! pass picks the law once (`match` on [`LawTable`]) and runs a monomorphised loop.

pub mod calibration;
pub mod hertz;
pub mod hooke;

use serde::{Deserialize, Serialize};

use crate::error::{DemError, check_range};
use crate::lanes::{Lanes, VL, pack, unpack};
use crate::material::{MAX_FRICTION, Material, Mixing, effective_moduli};
use crate::vec3::Vec3;

pub use hertz::{HertzCoeffs, HertzDamping};
pub use hooke::HookeCoeffs;

/// Geometry and kinematics of one contact, as seen from body `a`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairInput {
    /// Unit normal from the centre of `a` towards the centre of `b` (or towards the wall).
    pub normal: Vec3,
    /// Overlap δ = Ra + Rb − |xb − xa| (m), > 0 in contact.
    pub overlap: f64,
    /// Velocity of `a`'s contact point relative to `b`'s (m/s), rotation included.
    pub relative_velocity: Vec3,
    /// Effective radius R* = RaRb/(Ra+Rb) (m); Ra for a wall.
    pub effective_radius: f64,
    /// Effective mass m* (kg): ma·mb/(ma+mb); the mobile body's mass when the other is a wall or
    /// a non-integrated (fixed or prescribed-motion) particle.
    pub effective_mass: f64,
}

/// Result of one contact evaluation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairOutput {
    /// Total contact force on `a` (N); the force on `b` is its negative.
    pub force: Vec3,
    /// Tangential part of the force on `a` (N); torques are Ra·(n × Ft) on `a` and Rb·(n × Ft) on `b`.
    pub tangential: Vec3,
    /// Total normal force magnitude (elastic + damping, repulsive positive; N).
    pub normal_force: f64,
    /// True when the Coulomb limit was reached this step.
    pub sliding: bool,
}

/// A contact kernel: evaluates one contact and updates its history vector.
pub trait ContactKernel: Sync + Send + Copy {
    /// Evaluates the contact. `history` is the law's per-contact history (shear force for
    /// Hertz-Mindlin, shear displacement for LAMMPS Hooke), expressed in `a`'s frame.
    fn evaluate(&self, input: &PairInput, history: &mut Vec3, dt: f64) -> PairOutput;
    /// Stiffness-like scale used for stable-time-step estimates: the normal stiffness (N/m)
    /// at overlap `overlap` and effective radius `effective_radius`.
    fn normal_stiffness(&self, effective_radius: f64, overlap: f64) -> f64;
}

/// The inputs of `N` contacts in lanes ([`crate::lanes`]), component-major: what the force
/// pass hands a [`PackedKernel`]; lane k is contact k's [`PairInput`].
#[derive(Clone, Copy, Debug)]
pub(crate) struct PackedInput<L> {
    /// Unit normals (see [`PairInput::normal`]).
    pub normal: VL<L>,
    /// Overlaps δ, m.
    pub overlap: L,
    /// Relative contact-point velocities, m/s.
    pub relative_velocity: VL<L>,
    /// Effective radii R*, m.
    pub effective_radius: L,
    /// Effective masses m*, kg.
    pub effective_mass: L,
}

impl<L> PackedInput<L> {
    /// Contact k's input.
    #[inline(always)]
    pub fn unpack<const N: usize>(&self) -> [PairInput; N]
    where
        L: Lanes<N>,
    {
        let (n, v) = (unpack::<L, N>(self.normal), unpack::<L, N>(self.relative_velocity));
        let (d, r, m) =
            (self.overlap.to_array(), self.effective_radius.to_array(), self.effective_mass.to_array());
        std::array::from_fn(|k| PairInput {
            normal: n[k],
            overlap: d[k],
            relative_velocity: v[k],
            effective_radius: r[k],
            effective_mass: m[k],
        })
    }
}

/// The results of `N` contacts in lanes; lane k is contact k's [`PairOutput`].
#[derive(Clone, Copy, Debug)]
pub(crate) struct PackedOutput<L, const N: usize> {
    /// Total forces on `a`, N.
    pub force: VL<L>,
    /// Tangential parts, N.
    pub tangential: VL<L>,
    /// Total normal force magnitudes, N.
    pub normal_force: L,
    /// Whether each contact slid.
    pub sliding: [bool; N],
}

/// A kernel that evaluates `N` independent contacts at once, with results that are, bit for
/// bit, those of `N` [`ContactKernel::evaluate`] calls. The default makes exactly those
/// calls; a kernel may instead run the contacts in lanes.
pub(crate) trait PackedKernel: ContactKernel {
    /// Evaluates contact k with `coeffs[k]`, `input` lane k and `history[k]`.
    #[inline(always)]
    fn evaluate_packed<L: Lanes<N>, const N: usize>(
        coeffs: [&Self; N],
        input: &PackedInput<L>,
        history: [&mut Vec3; N],
        dt: f64,
    ) -> PackedOutput<L, N> {
        let inp = input.unpack::<N>();
        let mut out = [PairOutput::default(); N];
        for (k, h) in history.into_iter().enumerate() {
            out[k] = coeffs[k].evaluate(&inp[k], h, dt);
        }
        PackedOutput {
            force: pack::<L, N>(out.each_ref().map(|o| &o.force)),
            tangential: pack::<L, N>(out.each_ref().map(|o| &o.tangential)),
            normal_force: L::from_array(out.map(|o| o.normal_force)),
            sliding: out.map(|o| o.sliding),
        }
    }
}

/// Test support: the lane kernels against their scalar forms, bit for bit.
#[cfg(test)]
pub(crate) mod packed_check {
    use super::{PackedInput, PackedKernel, PairInput};
    use crate::lanes::{F2, F4, Lanes, pack, unpack};
    use crate::vec3::Vec3;

    /// 64 contacts with pseudo-random unit normals and velocities, overlaps around `overlap`,
    /// coefficient sets and history magnitudes taken in turn (a small xorshift generator:
    /// deterministic, no RNG dependency).
    pub fn cases<K: Copy>(coeffs: &[K], overlap: f64, history: [f64; 3]) -> Vec<(K, PairInput, Vec3)> {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut uniform = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        (0..64)
            .map(|k| {
                let d = [uniform(), uniform(), uniform()];
                let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                let inp = PairInput {
                    normal: [d[0] / r, d[1] / r, d[2] / r],
                    overlap: overlap * (1.5 + uniform()),
                    relative_velocity: [uniform(), uniform(), 0.1 * uniform()],
                    effective_radius: 0.01,
                    effective_mass: 0.02,
                };
                let h = history[k % 3];
                (coeffs[k % coeffs.len()], inp, [h * uniform(), h * uniform(), h * uniform()])
            })
            .collect()
    }

    /// Asserts that two- and four-lane evaluation of `cases` gives the scalar bits, and that
    /// the cases contain both sliding and sticking contacts.
    pub fn assert_packed_is_scalar<K: PackedKernel>(cases: &[(K, PairInput, Vec3)], dt: f64) {
        let slides = |(c, i, h): &(K, PairInput, Vec3)| c.evaluate(i, &mut h.clone(), dt).sliding;
        assert!(cases.iter().any(slides) && !cases.iter().all(slides), "cases must mix sliding and sticking");
        check::<K, F2, 2>(cases, dt);
        check::<K, F4, 4>(cases, dt);
    }

    fn check<K: PackedKernel, L: Lanes<N>, const N: usize>(cases: &[(K, PairInput, Vec3)], dt: f64) {
        for group in cases.chunks_exact(N) {
            let c: [&K; N] = std::array::from_fn(|k| &group[k].0);
            let inp: [PairInput; N] = std::array::from_fn(|k| group[k].1);
            let packed = PackedInput::<L> {
                normal: pack::<L, N>(inp.each_ref().map(|i| &i.normal)),
                overlap: L::from_array(inp.map(|i| i.overlap)),
                relative_velocity: pack::<L, N>(inp.each_ref().map(|i| &i.relative_velocity)),
                effective_radius: L::from_array(inp.map(|i| i.effective_radius)),
                effective_mass: L::from_array(inp.map(|i| i.effective_mass)),
            };
            let mut hist: [Vec3; N] = std::array::from_fn(|k| group[k].2);
            let out = K::evaluate_packed(c, &packed, hist.each_mut(), dt);
            let (f, t) = (unpack::<L, N>(out.force), unpack::<L, N>(out.tangential));
            let fnt = out.normal_force.to_array();
            for k in 0..N {
                let mut h = group[k].2;
                let o = group[k].0.evaluate(&group[k].1, &mut h, dt);
                let bits = |v: Vec3| v.map(f64::to_bits);
                assert_eq!(bits(h), bits(hist[k]), "history, contact {k}");
                assert_eq!(bits(o.force), bits(f[k]), "force, contact {k}");
                assert_eq!(bits(o.tangential), bits(t[k]), "tangential, contact {k}");
                assert_eq!(o.normal_force.to_bits(), fnt[k].to_bits(), "normal force, contact {k}");
                assert_eq!(o.sliding, out.sliding[k], "sliding, contact {k}");
            }
        }
    }
}

/// The contact law of a simulation, as configured by the user.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "law", rename_all = "kebab-case", deny_unknown_fields)]
pub enum ContactModel {
    /// Hertz-Mindlin, PFC form (thesis Eq. 3.1–3.2), with the chosen damping.
    HertzMindlin {
        /// Damping form (`pfc` = thesis Eq. 3.3; `calibrated` = delivers the restitution).
        #[serde(default)]
        damping: HertzDamping,
        /// How two materials mix (`pfc` = thesis Eq. 3.2b, `hertz` = textbook).
        #[serde(default)]
        mixing: Mixing,
    },
    /// Linear spring-dashpot with shear history, exactly LAMMPS `pair gran/hooke/history`.
    Hooke(HookeParams),
}

impl Default for ContactModel {
    fn default() -> Self {
        ContactModel::HertzMindlin { damping: HertzDamping::Pfc, mixing: Mixing::Pfc }
    }
}

/// Parameters of the LAMMPS `gran/hooke/history` law (LAMMPS `pair_gran` documentation):
/// F = (kn δ − m* γn vn) n − (kt Δs + m* γt vt), |Ft| ≤ μ|Fn|.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HookeParams {
    /// Normal spring constant kn, N/m, in (0, ∞).
    pub kn: f64,
    /// Tangential spring constant kt, N/m; LAMMPS default (None) is 2/7 kn.
    #[serde(default)]
    pub kt: Option<f64>,
    /// Normal damping γn, 1/s, in [0, ∞).
    pub gamma_n: f64,
    /// Tangential damping γt, 1/s; LAMMPS default (None) is γn/2.
    #[serde(default)]
    pub gamma_t: Option<f64>,
    /// Friction coefficient μ (LAMMPS `xmu`), in [0, ∞).
    pub friction: f64,
    /// LAMMPS `dampflag`: include tangential damping (the chute benchmark uses `false`).
    #[serde(default = "yes")]
    pub tangential_damping: bool,
    /// LAMMPS `limit_damping`: clamp the total normal force at zero (no attraction). LAMMPS
    /// default is off.
    #[serde(default)]
    pub limit_damping: bool,
}

fn yes() -> bool {
    true
}

/// Largest γn and γt accepted, as a multiple of the critical damping 2√(kn/m*) of a contact
/// between two of the lightest spheres (m* = m_min/2). At 10× critical the collision is already
/// fully overdamped (the spheres stick); larger values only make the explicit update of the
/// damping force unstable (γ Δt ≫ 1) and the energies non-finite.
pub const MAX_DAMPING_OVER_CRITICAL: f64 = 10.0;

impl HookeParams {
    /// Checks the ranges that need no particle: kn finite and positive; kt in [0, kn] (Mindlin's
    /// elastic ratio kt/kn = 2(1−ν)/(2−ν) is at most 1 for ν ≥ 0); γn, γt finite and ≥ 0;
    /// μ in [0, 100] like the materials' friction.
    pub fn validate(&self) -> Result<(), DemError> {
        check_range("contact.kn", self.kn, 0.0, f64::INFINITY, true, true)?;
        if let Some(kt) = self.kt {
            check_range("contact.kt", kt, 0.0, self.kn, false, false)
                .map_err(|e| note(e, "N/m: at most contact.kn (Mindlin: kt/kn = 2(1−ν)/(2−ν) ≤ 1)"))?;
        }
        check_range("contact.gamma_n", self.gamma_n, 0.0, f64::INFINITY, false, true)?;
        if let Some(g) = self.gamma_t {
            check_range("contact.gamma_t", g, 0.0, f64::INFINITY, false, true)?;
        }
        check_range("contact.friction", self.friction, 0.0, MAX_FRICTION, false, false)
            .map_err(|e| note(e, "(like materials[k].friction)"))
    }

    /// Checks γn and γt against [`MAX_DAMPING_OVER_CRITICAL`] × the critical damping
    /// 2√(kn/m*) of two spheres of the lightest mass `lightest_mass` (kg), m* = m/2.
    pub fn validate_damping(&self, lightest_mass: f64) -> Result<(), DemError> {
        let critical = 2.0 * (self.kn / (0.5 * lightest_mass)).sqrt();
        let cap = MAX_DAMPING_OVER_CRITICAL * critical;
        // γt as given (checked even when `tangential_damping = false` leaves it unused), or its
        // default γn/2.
        let gamma_t = self.gamma_t.unwrap_or(0.5 * self.gamma_n);
        for (field, g) in [("contact.gamma_n", self.gamma_n), ("contact.gamma_t", gamma_t)] {
            if g.is_nan() || g > cap {
                return Err(DemError::OutOfRange {
                    field: field.into(),
                    value: g,
                    expected: format!(
                        "[0, {cap:.6e}] 1/s: at most {MAX_DAMPING_OVER_CRITICAL} × the critical damping \
                         2√(kn/m*) = {critical:.6e} 1/s of two of the lightest spheres (m* = {:.6e} kg)",
                        0.5 * lightest_mass
                    ),
                });
            }
        }
        Ok(())
    }
}

/// Appends a note to the expected range of a [`DemError::OutOfRange`].
fn note(e: DemError, text: &str) -> DemError {
    match e {
        DemError::OutOfRange { field, value, expected } => {
            DemError::OutOfRange { field, value, expected: format!("{expected} {text}") }
        }
        e => e,
    }
}

/// A wall's material: rigid (only the particle deforms) or a species of the material table.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum WallMaterial {
    /// A rigid wall: E* = E/(1−ν²), G* = G/(2−ν) of the particle (Johnson 1985).
    Rigid,
    /// The wall is treated like a particle of the touching particle's own species and of
    /// infinite radius (R* = R); this is the PFC3D convention of using the ball's properties.
    #[default]
    SameAsParticle,
}

/// Contact coefficients of every species pair and every species–wall pair, mixed once.
#[derive(Clone, Debug)]
pub enum LawTable {
    /// Hertz-Mindlin tables.
    Hertz {
        /// ns × ns pair coefficients (row-major).
        pairs: Vec<HertzCoeffs>,
        /// ns × nwalls wall coefficients (species-major).
        walls: Vec<HertzCoeffs>,
    },
    /// LAMMPS Hooke tables.
    Hooke {
        /// ns × ns pair coefficients.
        pairs: Vec<HookeCoeffs>,
        /// ns × nwalls wall coefficients.
        walls: Vec<HookeCoeffs>,
    },
}

/// What a wall contributes to the mixing of a contact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallContactSpec {
    /// Wall elasticity.
    pub material: WallMaterial,
    /// Wall friction coefficient (the contact uses min(μ_particle, μ_wall)).
    pub friction: f64,
}

impl LawTable {
    /// Mixes the coefficients of every pair. `species` is the material table.
    pub fn build(
        model: &ContactModel,
        species: &[Material],
        walls: &[WallContactSpec],
    ) -> Result<Self, DemError> {
        let ns = species.len();
        match *model {
            ContactModel::HertzMindlin { damping, mixing } => {
                let mut pairs = Vec::with_capacity(ns * ns);
                for a in species {
                    for b in species {
                        let (e, g) = effective_moduli(a, Some(b), mixing);
                        let mu = a.friction.min(b.friction);
                        let eps = a.restitution.min(b.restitution);
                        pairs.push(HertzCoeffs::new(e, g, mu, eps, damping)?);
                    }
                }
                let mut wl = Vec::with_capacity(ns * walls.len());
                for a in species {
                    for w in walls {
                        let (e, g) = match w.material {
                            WallMaterial::Rigid => effective_moduli(a, None, mixing),
                            WallMaterial::SameAsParticle => effective_moduli(a, Some(a), mixing),
                        };
                        wl.push(HertzCoeffs::new(e, g, a.friction.min(w.friction), a.restitution, damping)?);
                    }
                }
                Ok(LawTable::Hertz { pairs, walls: wl })
            }
            ContactModel::Hooke(p) => {
                p.validate()?;
                let c = HookeCoeffs::from_params(&p);
                let pairs = vec![c; ns * ns];
                let mut wl = Vec::with_capacity(ns * walls.len());
                for _ in species {
                    for w in walls {
                        let mut cw = c;
                        cw.friction = c.friction.min(w.friction);
                        wl.push(cw);
                    }
                }
                Ok(LawTable::Hooke { pairs, walls: wl })
            }
        }
    }
}
