//! Measurements in a horizontal slab and in horizontal layers of a DEM state (thesis
//! Sec. 3.2.3, Eq. 3.5, 3.6a–h, 3.11; App. A.3).
//!
//! Coarse-graining in MercuryCG's terms: the x and y directions (periodic) are averaged over
//! the whole box; along z the kernel is a box — a slab [z_lo, z_hi] for the stress and the
//! bulk quantities, layers of thickness d_max for the profiles.
//!
//! # Stress in a slab (Irving–Kirkwood with a box kernel)
//! Compression-positive, as the thesis's σz and τxz:
//! σ_ij = (1/V) [ Σ_c φ_c (−f_i^c l_j^c) + Σ_p m_p u′_i u′_j ],
//! where for each contact c, f^c is the force on sphere a, l^c the branch vector from the centre
//! of a to the centre of b, and φ_c the fraction of that branch segment lying inside the slab
//! (the contact part Σ f ⊗ l / V of thesis Sec. 3.2.3, clipped to the slab); the kinetic sum
//! (thesis Eq. 3.5, σ^k = ρ v_s ⟨u′u′⟩) runs over the free spheres whose centres are in the
//! slab, with u′ the velocity relative to the mean flow. With this pairing of the two sums the
//! slab average of σ_zz equals, in a homogeneous steady state, the normal stress transmitted to
//! the boundaries exactly (momentum balance), so wall and slab stresses can be compared
//! without the volume corrections of PFC3D's measurement sphere.
//!
//! # Solid fraction, layers (App. A.3)
//! A sphere contributes to a slab or a layer the volume of its part between the two planes,
//! from spherical caps V_cap(h) = π h² (3R − h)/3 (App. A.3's `hb_`/`ht_` cases); the solid
//! fraction of a layer is Σ V / (A d_max) (Eq. 3.11) and mass-weighted layer velocities use the
//! mass portion m V_in/V (Eq. 3.6a–h: "the portion of the mass of particle b occupying layer L").

use serde::{Deserialize, Serialize};

use granflow_dem::Simulation;
use granflow_dem::vec3::Vec3;

/// A 3 × 3 tensor, row-major, Pa.
pub type Tensor = [[f64; 3]; 3];

/// Volume of a spherical cap of height `h` (0 ≤ h ≤ 2R) of a sphere of radius `r`:
/// π h² (3R − h)/3 (thesis App. A.3).
pub fn cap_volume(r: f64, h: f64) -> f64 {
    let h = h.clamp(0.0, 2.0 * r);
    std::f64::consts::PI * h * h * (3.0 * r - h) / 3.0
}

/// Volume of the part of a sphere (centre height `zc`, radius `r`) between the planes
/// z = `lo` and z = `hi` (lo ≤ hi), m³.
pub fn sphere_slab_volume(zc: f64, r: f64, lo: f64, hi: f64) -> f64 {
    let below = |p: f64| cap_volume(r, p - (zc - r));
    (below(hi) - below(lo)).max(0.0)
}

/// Fraction of the segment from height `za` to `zb` lying in [`lo`, `hi`]; a horizontal
/// segment counts fully when its height is inside (lo ≤ z < hi), else not at all.
pub fn segment_fraction(za: f64, zb: f64, lo: f64, hi: f64) -> f64 {
    let (a, b) = if za <= zb { (za, zb) } else { (zb, za) };
    if b == a {
        return if a >= lo && a < hi { 1.0 } else { 0.0 };
    }
    ((b.min(hi) - a.max(lo)) / (b - a)).max(0.0)
}

/// Volume of the intersection of a sphere of radius `big` and a sphere of radius `small` whose
/// centres are `dist` apart (the lens of two spheres, e.g. Weisstein, *MathWorld*,
/// "Sphere-Sphere Intersection": V = π (R + r − c)² (c² + 2cr − 3r² + 2cR + 6rR − 3R²)/(12c)),
/// m³.
pub fn sphere_sphere_volume(big: f64, small: f64, dist: f64) -> f64 {
    let (rb, rs, c) = (big.max(small), big.min(small), dist.abs());
    if c >= rb + rs {
        0.0
    } else if c <= rb - rs {
        4.0 / 3.0 * std::f64::consts::PI * rs * rs * rs
    } else {
        let h = rb + rs - c;
        std::f64::consts::PI
            * h
            * h
            * (c * c + 2.0 * c * rs - 3.0 * rs * rs + 2.0 * c * rb + 6.0 * rs * rb - 3.0 * rb * rb)
            / (12.0 * c)
    }
}

/// Solid fraction of the free spheres inside a measurement sphere (PFC3D's `measure`
/// porosity, used for the thesis's void ratios, Sec. 3.2.3 and App. A.1 `VoidRatio_2`): the
/// exact sphere–sphere intersection volumes, periodic images along the periodic axes included.
pub fn sphere_solid_fraction(sim: &Simulation, center: Vec3, radius: f64) -> f64 {
    let p = &sim.particles;
    let dom = sim.config().domain;
    let l = dom.lengths();
    let images = |k: usize| -> &'static [f64] { if dom.periodic[k] { &[-1.0, 0.0, 1.0] } else { &[0.0] } };
    let mut v = 0.0;
    for k in 0..p.len() {
        if !sim.is_free(k) {
            continue;
        }
        let d = dom.minimum_image([
            p.position[k][0] - center[0],
            p.position[k][1] - center[1],
            p.position[k][2] - center[2],
        ]);
        // An image at least R + r away along one axis is at least that far in all (√(x²) = |x|
        // exactly, and the sum under the root only adds non-negative terms): its volume is 0
        // and adding it would leave `v` unchanged, so it is skipped (the same bits, a ninth of
        // the work for the usual image).
        let reach = radius + p.radius[k];
        for &ix in images(0) {
            let ex = d[0] + ix * l[0];
            if ex.abs() >= reach {
                continue;
            }
            for &iy in images(1) {
                let ey = d[1] + iy * l[1];
                if ey.abs() >= reach {
                    continue;
                }
                for &iz in images(2) {
                    let ez = d[2] + iz * l[2];
                    if ez.abs() >= reach {
                        continue;
                    }
                    let c = (ex * ex + ey * ey + ez * ez).sqrt();
                    v += sphere_sphere_volume(radius, p.radius[k], c);
                }
            }
        }
    }
    v / (4.0 / 3.0 * std::f64::consts::PI * radius.powi(3))
}

/// A horizontal slab z ∈ [lo, hi] across the whole (periodic) box cross-section.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Slab {
    /// Lower plane, m.
    pub lo: f64,
    /// Upper plane, m.
    pub hi: f64,
    /// Horizontal area of the box A_h, m².
    pub area: f64,
}

impl Slab {
    /// Volume A_h (hi − lo), m³.
    pub fn volume(&self) -> f64 {
        self.area * (self.hi - self.lo)
    }
}

/// One measurement of a slab at one instant.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SlabSample {
    /// Contact part of the stress, (1/V) Σ φ (−f ⊗ l), Pa (compression positive).
    pub contact_stress: Tensor,
    /// Kinetic part Σ m u′ ⊗ u′ / V (thesis Eq. 3.5), Pa.
    pub kinetic_stress: Tensor,
    /// Solid volume fraction v_s of the slab (spherical-cap partial volumes).
    pub solid_fraction: f64,
    /// Free spheres with centres in the slab.
    pub spheres: usize,
    /// Contacts counted at those spheres (a contact between two of them counts twice).
    pub contact_ends: usize,
    /// Of those, sliding ones.
    pub sliding_ends: usize,
    /// Slope dū_x/dz of the mass-weighted least-squares fit of u_x over the slab's spheres, 1/s.
    pub velocity_gradient: f64,
}

impl SlabSample {
    /// Total stress (contact + kinetic), Pa.
    pub fn stress(&self) -> Tensor {
        let mut s = self.contact_stress;
        for (i, row) in s.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v += self.kinetic_stress[i][j];
            }
        }
        s
    }

    /// Coordination number: contacts per sphere with its centre in the slab (PFC3D's
    /// measurement-sphere `coord`, thesis Sec. 3.2.3). NaN without spheres.
    pub fn coordination_number(&self) -> f64 {
        self.contact_ends as f64 / self.spheres as f64
    }

    /// Sliding fraction: sliding contacts / contacts at the slab's spheres (thesis Sec. 3.2.3,
    /// Ch. 5 "SF"). Zero without contacts.
    pub fn sliding_fraction(&self) -> f64 {
        if self.contact_ends == 0 { 0.0 } else { self.sliding_ends as f64 / self.contact_ends as f64 }
    }
}

/// Measures the slab (module documentation). Only free (integrated) spheres count for the
/// kinetic part, the solid fraction and the contact counts; every contact counts for the
/// contact stress.
pub fn measure_slab(sim: &Simulation, slab: &Slab) -> SlabSample {
    let p = &sim.particles;
    let vol = slab.volume();
    let mut out = SlabSample::default();
    let mut inside = vec![false; p.len()];
    // Mean flow: mass-weighted least squares u_x = a + b z; means of u_y, u_z.
    let (mut sm, mut sz, mut szz, mut su, mut szu, mut suy, mut suz) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    let mut solid = 0.0;
    for (k, ins) in inside.iter_mut().enumerate() {
        if !sim.is_free(k) {
            continue;
        }
        let x = p.position[k];
        solid += sphere_slab_volume(x[2], p.radius[k], slab.lo, slab.hi);
        if x[2] >= slab.lo && x[2] < slab.hi {
            *ins = true;
            out.spheres += 1;
            let (m, u) = (p.mass[k], p.velocity[k]);
            sm += m;
            sz += m * x[2];
            szz += m * x[2] * x[2];
            su += m * u[0];
            szu += m * x[2] * u[0];
            suy += m * u[1];
            suz += m * u[2];
        }
    }
    out.solid_fraction = solid / vol;
    let (a, b) = if sm > 0.0 {
        let det = sm * szz - sz * sz;
        let b = if det > 0.0 { (sm * szu - sz * su) / det } else { 0.0 };
        ((su - b * sz) / sm, b)
    } else {
        (0.0, 0.0)
    };
    out.velocity_gradient = b;
    let (uy, uz) = if sm > 0.0 { (suy / sm, suz / sm) } else { (0.0, 0.0) };
    for (k, _) in inside.iter().enumerate().filter(|(_, ins)| **ins) {
        let x = p.position[k];
        let u = p.velocity[k];
        let d: Vec3 = [u[0] - (a + b * x[2]), u[1] - uy, u[2] - uz];
        let m = p.mass[k] / vol;
        for i in 0..3 {
            for j in 0..3 {
                out.kinetic_stress[i][j] += m * d[i] * d[j];
            }
        }
    }
    for c in sim.contacts() {
        let za = p.position[c.index_a][2];
        let zb = za + c.branch[2];
        let phi = segment_fraction(za, zb, slab.lo, slab.hi);
        if phi > 0.0 {
            let w = phi / vol;
            for i in 0..3 {
                for j in 0..3 {
                    out.contact_stress[i][j] -= w * c.force[i] * c.branch[j];
                }
            }
        }
        for k in [c.index_a, c.index_b] {
            if inside[k] {
                out.contact_ends += 1;
                if c.sliding {
                    out.sliding_ends += 1;
                }
            }
        }
    }
    out
}

/// Horizontal layers of equal thickness stacked from a base height (thesis Sec. 3.2.3: layers
/// d_max thick starting at the top of the bottom boundary layer; App. A.3).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Layers {
    /// Bottom of layer 0, m.
    pub base: f64,
    /// Layer thickness (d_max), m.
    pub thickness: f64,
    /// Number of layers.
    pub count: usize,
    /// Horizontal area A_h, m².
    pub area: f64,
}

/// Sums accumulated for one layer over spheres and samples (thesis Eq. 3.6a–h, 3.11), with
/// the mass portion m_b^L = m_b V_b^L / V_b of each sphere in the layer.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LayerSums {
    /// Σ V_b^L, m³ (solid volume in the layer, summed over samples).
    pub volume: f64,
    /// Σ m_b^L, kg.
    pub mass: f64,
    /// Σ m u_x, kg m/s.
    pub mux: f64,
    /// Σ m u_x², kg m²/s².
    pub mux2: f64,
    /// Σ m u_y.
    pub muy: f64,
    /// Σ m u_y².
    pub muy2: f64,
    /// Σ m u_z.
    pub muz: f64,
    /// Σ m u_z².
    pub muz2: f64,
    /// Σ m u_x u_z.
    pub muxz: f64,
    /// Samples accumulated (N_t of Eq. 3.11).
    pub samples: u64,
}

impl LayerSums {
    /// Adds another accumulation.
    pub fn add(&mut self, o: &LayerSums) {
        self.volume += o.volume;
        self.mass += o.mass;
        self.mux += o.mux;
        self.mux2 += o.mux2;
        self.muy += o.muy;
        self.muy2 += o.muy2;
        self.muz += o.muz;
        self.muz2 += o.muz2;
        self.muxz += o.muxz;
        self.samples += o.samples;
    }
}

/// Time-and-sphere averaged profile values of one layer.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LayerProfile {
    /// Height of the layer centre, m.
    pub z: f64,
    /// Solid fraction ⟨v_s^L⟩ = Σ V / (N_t A d_max) (Eq. 3.11).
    pub solid_fraction: f64,
    /// Mean velocity ⟨ū_xL⟩ (Eq. 3.6a), m/s.
    pub mean_velocity_x: f64,
    /// √⟨u′²_xL⟩ (Eq. 3.6b), m/s.
    pub fluctuation_x: f64,
    /// √⟨u²_yL⟩ (Eq. 3.6c), m/s.
    pub fluctuation_y: f64,
    /// √⟨u²_zL⟩ (Eq. 3.6d), m/s.
    pub fluctuation_z: f64,
    /// ⟨u′_x u_z⟩ of the layer (Eq. 3.6h for one layer), m²/s².
    pub velocity_correlation_xz: f64,
}

impl Layers {
    /// Height of the centre of layer `l`, m.
    pub fn center(&self, l: usize) -> f64 {
        self.base + (l as f64 + 0.5) * self.thickness
    }

    /// Adds one sample of the free spheres to `sums` (length `count`).
    pub fn accumulate(&self, sim: &Simulation, sums: &mut [LayerSums]) {
        debug_assert_eq!(sums.len(), self.count);
        let p = &sim.particles;
        let top = self.base + self.count as f64 * self.thickness;
        for k in 0..p.len() {
            if !sim.is_free(k) {
                continue;
            }
            let (z, r) = (p.position[k][2], p.radius[k]);
            if z + r <= self.base || z - r >= top {
                continue;
            }
            let first = (((z - r - self.base) / self.thickness).floor().max(0.0)) as usize;
            let last = ((((z + r - self.base) / self.thickness).floor()) as usize).min(self.count - 1);
            let vsph = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
            let u = p.velocity[k];
            for (l, s) in sums.iter_mut().enumerate().take(last + 1).skip(first) {
                let lo = self.base + l as f64 * self.thickness;
                let v = sphere_slab_volume(z, r, lo, lo + self.thickness);
                if v <= 0.0 {
                    continue;
                }
                let m = p.mass[k] * v / vsph;
                s.volume += v;
                s.mass += m;
                s.mux += m * u[0];
                s.mux2 += m * u[0] * u[0];
                s.muy += m * u[1];
                s.muy2 += m * u[1] * u[1];
                s.muz += m * u[2];
                s.muz2 += m * u[2] * u[2];
                s.muxz += m * u[0] * u[2];
            }
        }
        for s in sums.iter_mut() {
            s.samples += 1;
        }
    }

    /// Profile of layer `l` from its accumulated sums (Eq. 3.6a–d, 3.6h, 3.11). Layers without
    /// mass give zero solid fraction and NaN velocities.
    pub fn profile(&self, l: usize, s: &LayerSums) -> LayerProfile {
        let ux = s.mux / s.mass;
        LayerProfile {
            z: self.center(l),
            solid_fraction: s.volume / (s.samples.max(1) as f64 * self.area * self.thickness),
            mean_velocity_x: ux,
            fluctuation_x: (s.mux2 / s.mass - ux * ux).max(0.0).sqrt(),
            fluctuation_y: (s.muy2 / s.mass).sqrt(),
            fluctuation_z: (s.muz2 / s.mass).sqrt(),
            velocity_correlation_xz: s.muxz / s.mass - ux * s.muz / s.mass,
        }
    }
}

/// Fluctuation velocities of a set of layers (thesis Eq. 3.6e–h): mass-weighted over the
/// layers, each sphere's u_x taken relative to the mean ū_L of its layer given in `means`.
/// Returns (⟨u′²_x⟩, ⟨u²_y⟩, ⟨u²_z⟩, ⟨u′_x u_z⟩), m²/s².
pub fn central_fluctuations(sums: &[LayerSums], means: &[f64]) -> [f64; 4] {
    let (mut m, mut xx, mut yy, mut zz, mut xz) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (s, &u) in sums.iter().zip(means) {
        m += s.mass;
        // Σ m (u_x − ū)² = Σ m u_x² − 2 ū Σ m u_x + ū² Σ m.
        xx += s.mux2 - 2.0 * u * s.mux + u * u * s.mass;
        yy += s.muy2;
        zz += s.muz2;
        xz += s.muxz - u * s.muz;
    }
    [xx / m, yy / m, zz / m, xz / m]
}

/// Slope b and intercept a of the unweighted least-squares line y = a + b x.
pub fn linear_fit(x: &[f64], y: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    let b = sxy / sxx;
    (b, my - b * mx)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cap_and_slab_volumes() {
        let r = 0.3;
        let full = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        assert!((cap_volume(r, 2.0 * r) - full).abs() < 1e-15);
        assert!((cap_volume(r, r) - 0.5 * full).abs() < 1e-15);
        // A slab through the centre of thickness 2t: π (R² t·2 − (2/3) t³) (integral of π(R² − z²)).
        let t = 0.1;
        let exact = std::f64::consts::PI * (2.0 * r * r * t - 2.0 / 3.0 * t * t * t);
        assert!((sphere_slab_volume(1.0, r, 1.0 - t, 1.0 + t) - exact).abs() < 1e-15);
        // Partial volumes of consecutive layers add up to the sphere.
        let s: f64 =
            (0..10).map(|l| sphere_slab_volume(1.05, r, 0.5 + 0.1 * l as f64, 0.6 + 0.1 * l as f64)).sum();
        assert!((s - full).abs() < 1e-15, "{s} {full}");
    }

    #[test]
    fn lens_volume_limits() {
        let pi = std::f64::consts::PI;
        // Touching: 0; concentric: the small sphere; equal spheres at distance R: 5πR³/12.
        assert_eq!(sphere_sphere_volume(2.0, 1.0, 3.0), 0.0);
        assert!((sphere_sphere_volume(2.0, 1.0, 0.5) - 4.0 / 3.0 * pi).abs() < 1e-14);
        assert!((sphere_sphere_volume(1.0, 1.0, 1.0) - 5.0 * pi / 12.0).abs() < 1e-14);
        // Continuous at internal tangency c = R − r.
        let a = sphere_sphere_volume(2.0, 1.0, 1.0 + 1e-9);
        assert!((a - 4.0 / 3.0 * pi).abs() < 1e-7, "{a}");
        // A small sphere centred on the big sphere's surface, r ≪ R: about half inside.
        let h = sphere_sphere_volume(100.0, 1.0, 100.0) / (4.0 / 3.0 * pi);
        assert!((h - 0.5).abs() < 0.01, "{h}");
    }

    #[test]
    fn segment_fractions() {
        assert_eq!(segment_fraction(0.0, 1.0, 0.25, 0.75), 0.5);
        assert_eq!(segment_fraction(1.0, 0.0, 0.5, 2.0), 0.5);
        assert_eq!(segment_fraction(0.0, 1.0, 2.0, 3.0), 0.0);
        assert_eq!(segment_fraction(0.5, 0.5, 0.0, 1.0), 1.0);
        assert_eq!(segment_fraction(1.0, 1.0, 0.0, 1.0), 0.0);
    }

    #[test]
    fn fit_and_fluctuations() {
        let (b, a) = linear_fit(&[0.0, 1.0, 2.0], &[1.0, 3.0, 5.0]);
        assert!((b - 2.0).abs() < 1e-15 && (a - 1.0).abs() < 1e-15);
        // One layer, two equal masses at u_x = ū ± 1: ⟨u′²_x⟩ = 1.
        let s = LayerSums { mass: 2.0, mux: 2.0 * 3.0, mux2: 16.0 + 4.0, ..Default::default() };
        let f = central_fluctuations(&[s], &[3.0]);
        assert!((f[0] - 1.0).abs() < 1e-15, "{f:?}");
    }
}
