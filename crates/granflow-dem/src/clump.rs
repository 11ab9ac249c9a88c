//! Rigid clumps: templates of overlapping member spheres and their mass properties.
//!
//! A [`ClumpTemplate`] lists member spheres (centre, radius) in its own frame. [`ClumpShape`]
//! turns it into what the engine integrates: the volume of the union of the members (overlaps
//! counted once), its centroid, its inertia tensor per unit density and the principal axes, the
//! members re-expressed in the principal frame. A shape is computed once and scaled for each
//! clump ([`ClumpShape::scale_for_volume`]): volume ∝ s³, inertia ∝ s⁵.
//!
//! # Mass properties
//! - Members that do not overlap: exact, each sphere V = 4/3 π R³, I = 2/5 m R² about its
//!   centre, moved to the centroid by the parallel-axis theorem.
//! - Overlapping members (the union has no simple closed form once three spheres share a
//!   region, as in the thesis's angular particle): integration over columns. The (x, y) plane
//!   of the bounding box is cut into N × N cells; through each cell's centre the z-intervals
//!   covered by the members are joined exactly, and 1, z, z² are integrated over the union of
//!   intervals in closed form, x and y by the cell's exact moments of its own width. The only
//!   error is the 2-D quadrature of a function with square-root edges (order N^-1.5); it is
//!   estimated by repeating the integration with N/2 and stated as
//!   [`MassProperties::relative_error`] (the difference of the two, relative to the value:
//!   larger than the error of the finer one).
//!
//! Principal axes: the symmetric eigen-decomposition of `nalgebra`; the axes are ordered by
//! increasing moment and made a proper rotation (determinant +1).

use serde::{Deserialize, Serialize};

use crate::error::{DemError, check_range};
use crate::quat::{self, Quat};
use crate::vec3::{Vec3, add, dot, norm2, scale, sub};

/// Largest number of member spheres in a template.
pub const MAX_MEMBERS: usize = 64;

/// Default number of cells along each side of the column integration
/// ([`ClumpShape::new`]); relative error of the thesis's angular particle ≈ 10⁻⁵.
pub const DEFAULT_RESOLUTION: usize = 1200;

/// One member sphere of a template.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MemberSphere {
    /// Centre in the template's frame, m (or any length unit: templates are scaled).
    pub center: Vec3,
    /// Radius (> 0), in the same unit.
    pub radius: f64,
}

/// A rigid clump's member spheres in its own frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClumpTemplate {
    /// Name (for messages and outputs).
    pub name: String,
    /// Member spheres (1 to [`MAX_MEMBERS`]); they must form one connected body.
    pub spheres: Vec<MemberSphere>,
}

impl ClumpTemplate {
    /// The thesis's angular particle (Sec. 5.3.1, Fig. 5.7; App. A.4 `clump template make
    /// angular_particle`): three spheres of radius d/2 centred at (d/8, 0, 0), (7d/8, 0, 0)
    /// and (d/2, 0, h), here with d = 1. Sec. 5.3.1 writes h = √3 d/2 = 0.866 d; the listing's
    /// template (d = 6 mm: radii 3 mm, centres 0.75, 5.25 and (3, 0, 5.2) mm) has
    /// h = 5.2/6 d = 0.8667 d, which is used here (the listing is what ran).
    pub fn thesis_angular() -> Self {
        let r = 0.5;
        let h = 0.0052 / 0.006;
        Self {
            name: "thesis-angular".into(),
            spheres: vec![
                MemberSphere { center: [0.125, 0.0, 0.0], radius: r },
                MemberSphere { center: [0.875, 0.0, 0.0], radius: r },
                MemberSphere { center: [0.5, 0.0, h], radius: r },
            ],
        }
    }

    /// Checks the template: 1 to [`MAX_MEMBERS`] spheres, finite centres, positive radii, and
    /// one connected body (every member overlaps or touches another, transitively). `field`
    /// names the template in errors (e.g. `clumps.templates[0]`).
    pub fn validate(&self, field: &str) -> Result<(), DemError> {
        let n = self.spheres.len();
        if n == 0 || n > MAX_MEMBERS {
            return Err(DemError::OutOfRange {
                field: format!("{field}.spheres"),
                value: n as f64,
                expected: format!("1 to {MAX_MEMBERS} member spheres"),
            });
        }
        for (k, s) in self.spheres.iter().enumerate() {
            for c in 0..3 {
                check_range(&format!("{field}.spheres[{k}].center"), s.center[c], -1e12, 1e12, false, false)?;
            }
            check_range(&format!("{field}.spheres[{k}].radius"), s.radius, 0.0, 1e12, true, false)?;
        }
        // Connectivity by a flood fill over touching members.
        let mut seen = vec![false; n];
        let mut stack = vec![0usize];
        seen[0] = true;
        while let Some(i) = stack.pop() {
            let a = self.spheres[i];
            for (j, b) in self.spheres.iter().enumerate() {
                if !seen[j] && norm2(sub(a.center, b.center)) <= (a.radius + b.radius).powi(2) {
                    seen[j] = true;
                    stack.push(j);
                }
            }
        }
        if let Some(j) = seen.iter().position(|s| !s) {
            return Err(DemError::InvalidSetup(format!(
                "{field}.spheres[{j}] touches no other member: a clump must be one connected body"
            )));
        }
        Ok(())
    }

    fn any_overlap(&self) -> bool {
        let s = &self.spheres;
        (0..s.len()).any(|i| {
            (i + 1..s.len())
                .any(|j| norm2(sub(s[i].center, s[j].center)) < (s[i].radius + s[j].radius).powi(2))
        })
    }
}

/// Volume, centroid and inertia of a body of unit density.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MassProperties {
    /// Volume of the union of the members.
    pub volume: f64,
    /// Centroid (in the template's frame).
    pub centroid: Vec3,
    /// Inertia tensor about the centroid per unit density (rows, template frame).
    pub inertia: [Vec3; 3],
    /// Estimated relative error of the volume and the inertia (0 when exact).
    pub relative_error: f64,
}

/// Volume and moments (∫1, ∫x, ∫y, ∫z, ∫x², ∫y², ∫z², ∫xy, ∫xz, ∫yz) of the union.
type Moments = [f64; 10];

impl MassProperties {
    /// The mass properties of a template: exact for members that do not overlap, otherwise by
    /// column integration with `resolution` cells a side (see the module documentation).
    pub fn of(template: &ClumpTemplate, resolution: usize) -> Result<Self, DemError> {
        template.validate("clump template")?;
        if !(8..=20_000).contains(&resolution) {
            return Err(DemError::OutOfRange {
                field: "clump resolution".into(),
                value: resolution as f64,
                expected: "8 to 20000 cells a side".into(),
            });
        }
        if !template.any_overlap() {
            return Ok(Self::from_moments(&disjoint_moments(template), 0.0));
        }
        let fine = column_moments(template, resolution);
        let coarse = column_moments(template, resolution / 2);
        let a = Self::from_moments(&fine, 0.0);
        let b = Self::from_moments(&coarse, 0.0);
        let tr = |m: &MassProperties| m.inertia[0][0] + m.inertia[1][1] + m.inertia[2][2];
        let err = ((a.volume - b.volume) / a.volume).abs().max(((tr(&a) - tr(&b)) / tr(&a)).abs());
        Ok(Self { relative_error: err, ..a })
    }

    fn from_moments(m: &Moments, relative_error: f64) -> Self {
        let v = m[0];
        let c = [m[1] / v, m[2] / v, m[3] / v];
        // Second moments about the centroid: ∫(x − cx)² = ∫x² − V cx², ∫(x − cx)(y − cy) = ∫xy − V cx cy.
        let xx = m[4] - v * c[0] * c[0];
        let yy = m[5] - v * c[1] * c[1];
        let zz = m[6] - v * c[2] * c[2];
        let xy = m[7] - v * c[0] * c[1];
        let xz = m[8] - v * c[0] * c[2];
        let yz = m[9] - v * c[1] * c[2];
        let inertia = [[yy + zz, -xy, -xz], [-xy, xx + zz, -yz], [-xz, -yz, xx + yy]];
        Self { volume: v, centroid: c, inertia, relative_error }
    }
}

/// Exact moments of members that do not overlap: a sphere of radius R about its centre has
/// ∫1 = 4/3 π R³ and ∫x'² = 4/15 π R⁵ along each axis (so I = 2/5 m R²).
fn disjoint_moments(t: &ClumpTemplate) -> Moments {
    let mut m = [0.0; 10];
    for s in &t.spheres {
        let v = 4.0 / 3.0 * std::f64::consts::PI * s.radius.powi(3);
        let q = 4.0 / 15.0 * std::f64::consts::PI * s.radius.powi(5);
        let c = s.center;
        m[0] += v;
        for k in 0..3 {
            m[1 + k] += v * c[k];
            m[4 + k] += q + v * c[k] * c[k];
        }
        m[7] += v * c[0] * c[1];
        m[8] += v * c[0] * c[2];
        m[9] += v * c[1] * c[2];
    }
    m
}

/// Moments of the union by column integration on `n` × `n` cells of the (x, y) bounding box.
fn column_moments(t: &ClumpTemplate, n: usize) -> Moments {
    let s = &t.spheres;
    let lo = |k: usize| s.iter().map(|m| m.center[k] - m.radius).fold(f64::INFINITY, f64::min);
    let hi = |k: usize| s.iter().map(|m| m.center[k] + m.radius).fold(f64::NEG_INFINITY, f64::max);
    let (x0, y0) = (lo(0), lo(1));
    let (hx, hy) = ((hi(0) - x0) / n as f64, (hi(1) - y0) / n as f64);
    let area = hx * hy;
    let mut m = [0.0; 10];
    let mut iv: Vec<(f64, f64)> = Vec::with_capacity(s.len());
    for i in 0..n {
        let x = x0 + (i as f64 + 0.5) * hx;
        // Exact mean of x² over the cell's width: x_c² + h²/12.
        let x2 = x * x + hx * hx / 12.0;
        for j in 0..n {
            let y = y0 + (j as f64 + 0.5) * hy;
            let y2 = y * y + hy * hy / 12.0;
            iv.clear();
            for sp in s {
                let rho2 = (x - sp.center[0]).powi(2) + (y - sp.center[1]).powi(2);
                let r2 = sp.radius * sp.radius;
                if rho2 < r2 {
                    let h = (r2 - rho2).sqrt();
                    iv.push((sp.center[2] - h, sp.center[2] + h));
                }
            }
            if iv.is_empty() {
                continue;
            }
            iv.sort_by(|a, b| a.0.total_cmp(&b.0));
            let (mut a, mut b) = iv[0];
            let add_interval = |a: f64, b: f64, m: &mut Moments| {
                let l = b - a;
                let z1 = 0.5 * (b * b - a * a);
                let z2 = (b * b * b - a * a * a) / 3.0;
                m[0] += area * l;
                m[1] += area * x * l;
                m[2] += area * y * l;
                m[3] += area * z1;
                m[4] += area * x2 * l;
                m[5] += area * y2 * l;
                m[6] += area * z2;
                m[7] += area * x * y * l;
                m[8] += area * x * z1;
                m[9] += area * y * z1;
            };
            for &(c, d) in &iv[1..] {
                if c > b {
                    add_interval(a, b, &mut m);
                    (a, b) = (c, d);
                } else if d > b {
                    b = d;
                }
            }
            add_interval(a, b, &mut m);
        }
    }
    m
}

/// A template ready for the engine: mass properties, principal frame and the members in it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClumpShape {
    /// The template it was made from.
    pub template: ClumpTemplate,
    /// Mass properties per unit density, in the template's units.
    pub properties: MassProperties,
    /// Principal moments per unit density (ascending), template units⁵.
    pub principal_inertia: Vec3,
    /// Rotation from the principal frame to the template frame (det +1).
    pub principal_to_template: Quat,
    /// Member centres relative to the centroid in the principal frame, template units.
    pub member_offsets: Vec<Vec3>,
}

impl ClumpShape {
    /// Mass properties and principal frame of `template` (column integration with
    /// [`DEFAULT_RESOLUTION`] cells a side where members overlap).
    pub fn new(template: ClumpTemplate) -> Result<Self, DemError> {
        Self::with_resolution(template, DEFAULT_RESOLUTION)
    }

    /// As [`ClumpShape::new`] with `resolution` cells a side.
    pub fn with_resolution(template: ClumpTemplate, resolution: usize) -> Result<Self, DemError> {
        let properties = MassProperties::of(&template, resolution)?;
        let a = nalgebra::Matrix3::from_fn(|r, c| properties.inertia[r][c]);
        let eig = nalgebra::SymmetricEigen::new(a);
        let mut order = [0usize, 1, 2];
        order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
        let principal_inertia = order.map(|i| eig.eigenvalues[i]);
        if principal_inertia[0] <= 0.0 {
            return Err(DemError::InvalidSetup(format!(
                "clump template {}: its inertia is not positive definite ({principal_inertia:?})",
                template.name
            )));
        }
        // Columns of `axes` = principal axes in the template frame; a proper rotation.
        let mut axes = [[0.0; 3]; 3];
        for (c, &i) in order.iter().enumerate() {
            for (r, row) in axes.iter_mut().enumerate() {
                row[c] = eig.eigenvectors[(r, i)];
            }
        }
        let col = |k: usize| [axes[0][k], axes[1][k], axes[2][k]];
        if dot(crate::vec3::cross(col(0), col(1)), col(2)) < 0.0 {
            for row in &mut axes {
                row[2] = -row[2];
            }
        }
        let principal_to_template = quat::from_matrix(&axes);
        let r = quat::to_matrix(principal_to_template);
        let member_offsets = template
            .spheres
            .iter()
            .map(|s| quat::mat_t_vec(&r, sub(s.center, properties.centroid)))
            .collect();
        Ok(Self { template, properties, principal_inertia, principal_to_template, member_offsets })
    }

    /// The length factor that gives the clump the volume of a sphere of diameter `diameter`
    /// (thesis Sec. 3.3.2: angular particles of the same volume as the spheres they replace).
    pub fn scale_for_volume(&self, diameter: f64) -> f64 {
        let v = std::f64::consts::PI / 6.0 * diameter.powi(3);
        (v / self.properties.volume).cbrt()
    }

    /// Radius of the smallest sphere about the centroid that holds every member, template units.
    pub fn bounding_radius(&self) -> f64 {
        self.member_offsets
            .iter()
            .zip(&self.template.spheres)
            .map(|(b, m)| norm2(*b).sqrt() + m.radius)
            .fold(0.0, f64::max)
    }

    /// Member centre k in the space frame for a clump at `center` (its centroid) with the
    /// template's orientation `orientation` and length factor `scale`.
    pub fn member_position(&self, k: usize, center: Vec3, orientation: Quat, scale_factor: f64) -> Vec3 {
        let q = quat::mul(orientation, self.principal_to_template);
        add(center, scale(quat::mat_vec(&quat::to_matrix(q), self.member_offsets[k]), scale_factor))
    }
}

/// The built-in template names.
pub const BUILTIN_TEMPLATES: &[&str] = &["thesis-angular"];

/// `[clumps]` of a config: a fraction of the generated spheres replaced by clumps of one
/// template, each of the volume of the sphere it replaces, centred on it, with a uniformly
/// random orientation (thesis Sec. 3.3.2; App. A.4 `clump replace 1 angular_particle frac_cl`).
/// The template is a built-in (`template = "thesis-angular"`, the default) or the user's own
/// member spheres (`spheres = [{ center = [x, y, z], radius = r }, …]`, any length unit, then
/// `template` only names it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClumpReplacement {
    /// A built-in template's name ([`BUILTIN_TEMPLATES`]), or the name of `spheres`.
    #[serde(default = "default_template")]
    pub template: String,
    /// The member spheres of a user template (empty: the built-in `template`).
    #[serde(default)]
    pub spheres: Vec<MemberSphere>,
    /// Fraction of the spheres replaced, in [0, 1] (App. A.4 `frac_cl`; 1 = every sphere).
    pub fraction: f64,
    /// Seed of the choice of spheres and of the orientations.
    #[serde(default)]
    pub seed: u64,
}

fn default_template() -> String {
    "thesis-angular".into()
}

impl ClumpReplacement {
    /// Every sphere replaced by the thesis's angular particle (seed 0).
    pub fn thesis_angular(fraction: f64) -> Self {
        Self { template: default_template(), spheres: Vec::new(), fraction, seed: 0 }
    }

    /// Checks the fraction and the template; `field` names the section (e.g. `clumps`).
    pub fn validate(&self, field: &str) -> Result<(), DemError> {
        check_range(&format!("{field}.fraction"), self.fraction, 0.0, 1.0, false, false)?;
        self.template(field)?.validate(field)
    }

    /// The template itself.
    pub fn template(&self, field: &str) -> Result<ClumpTemplate, DemError> {
        if !self.spheres.is_empty() {
            return Ok(ClumpTemplate { name: self.template.clone(), spheres: self.spheres.clone() });
        }
        match self.template.as_str() {
            "thesis-angular" => Ok(ClumpTemplate::thesis_angular()),
            n => Err(DemError::InvalidSetup(format!(
                "{field}.template = \"{n}\" is not a built-in template (built-in: {}; or give the member \
                 spheres as {field}.spheres = [{{ center = [x, y, z], radius = r }}, …])",
                BUILTIN_TEMPLATES.join(", ")
            ))),
        }
    }

    /// The shape of the template (mass properties computed once).
    pub fn shape(&self, field: &str) -> Result<ClumpShape, DemError> {
        ClumpShape::new(self.template(field)?)
    }

    /// How many of `n` spheres are replaced: n × fraction rounded half up (App. A.4's
    /// `n_cl`).
    pub fn count(&self, n: usize) -> usize {
        let x = n as f64 * self.fraction;
        let whole = x.floor();
        ((if x - whole >= 0.5 { whole + 1.0 } else { whole }) as usize).min(n)
    }

    /// For each of `n` spheres, `Some(orientation)` if it becomes a clump: a seeded random
    /// choice of [`ClumpReplacement::count`] spheres and uniformly random orientations.
    pub fn plan(&self, n: usize) -> Vec<Option<Quat>> {
        use rand::{RngExt, SeedableRng, seq::SliceRandom};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(self.seed);
        let mut order: Vec<usize> = (0..n).collect();
        order.shuffle(&mut rng);
        let mut out = vec![None; n];
        for &k in &order[..self.count(n)] {
            out[k] = Some(quat::uniform_random([rng.random(), rng.random(), rng.random()]));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use std::f64::consts::PI;

    fn two(dist: f64) -> ClumpTemplate {
        ClumpTemplate {
            name: "pair".into(),
            spheres: vec![
                MemberSphere { center: [0.0, 0.0, 0.0], radius: 0.5 },
                MemberSphere { center: [dist, 0.0, 0.0], radius: 0.5 },
            ],
        }
    }

    #[test]
    fn one_sphere_is_exact() {
        let t = ClumpTemplate {
            name: "ball".into(),
            spheres: vec![MemberSphere { center: [0.2, -0.1, 3.0], radius: 0.7 }],
        };
        let s = ClumpShape::new(t).unwrap();
        let v = 4.0 / 3.0 * PI * 0.7f64.powi(3);
        assert_eq!(s.properties.relative_error, 0.0);
        assert!((s.properties.volume - v).abs() < 1e-15);
        for k in 0..3 {
            assert!((s.principal_inertia[k] - 0.4 * v * 0.49).abs() < 1e-14);
        }
        assert!(s.member_offsets[0].iter().all(|x| x.abs() < 1e-14));
    }

    #[test]
    fn touching_spheres_by_the_parallel_axis_theorem() {
        // Two spheres of radius 1/2 touching at the origin: V = 2 · π/6; about the long axis
        // I = 2 · 2/5 m R²; across it 2 · (2/5 m R² + m (1/2)²) with m = π/6.
        let s = ClumpShape::new(two(1.0)).unwrap();
        let m = PI / 6.0;
        assert!((s.properties.volume - 2.0 * m).abs() < 1e-15);
        let want =
            [2.0 * 0.4 * m * 0.25, 2.0 * (0.4 * m * 0.25 + m * 0.25), 2.0 * (0.4 * m * 0.25 + m * 0.25)];
        for (got, want) in s.principal_inertia.iter().zip(want) {
            assert!((got - want).abs() < 1e-14, "{:?}", s.principal_inertia);
        }
    }

    #[test]
    fn overlapping_pair_matches_the_lens_formula() {
        // Union of two spheres of radius R with centres a distance c apart:
        // V = 2 · 4/3 π R³ − π (4R + c)(2R − c)² / 12 (the lens of two equal spheres).
        for c in [0.3, 0.75, 0.95] {
            let s = ClumpShape::new(two(c)).unwrap();
            let r: f64 = 0.5;
            let v = 2.0 * 4.0 / 3.0 * PI * r.powi(3) - PI * (4.0 * r + c) * (2.0 * r - c).powi(2) / 12.0;
            let rel = (s.properties.volume - v).abs() / v;
            assert!(rel < 2e-5, "c = {c}: {} vs {v}, rel {rel:e}", s.properties.volume);
            assert!(
                rel <= s.properties.relative_error * 3.0 + 1e-12,
                "stated error {:e} below the true {rel:e}",
                s.properties.relative_error
            );
            assert!((s.properties.centroid[0] - 0.5 * c).abs() < 1e-9);
        }
    }

    /// An independent estimate by Monte Carlo: uniform points in the bounding box, each
    /// counted once if inside any member.
    fn monte_carlo(t: &ClumpTemplate, n: usize) -> (f64, f64, Vec3, [f64; 3]) {
        let lo = [-0.5, -0.5, -0.5];
        let hi = [1.375, 0.5, 1.3667];
        let box_v: f64 = (0..3).map(|k| hi[k] - lo[k]).product();
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
        let (mut hits, mut sx, mut s2) = (0usize, [0.0; 3], [0.0; 3]);
        for _ in 0..n {
            let p: Vec3 = std::array::from_fn(|k| lo[k] + (hi[k] - lo[k]) * rng.random::<f64>());
            if t.spheres.iter().any(|s| norm2(sub(p, s.center)) < s.radius * s.radius) {
                hits += 1;
                for k in 0..3 {
                    sx[k] += p[k];
                    s2[k] += p[k] * p[k];
                }
            }
        }
        let f = hits as f64 / n as f64;
        let v = box_v * f;
        let v_err = box_v * (f * (1.0 - f) / n as f64).sqrt();
        let c = sx.map(|x| x / hits as f64);
        // Second moments about the centroid, per unit volume.
        let var: [f64; 3] = std::array::from_fn(|k| s2[k] / hits as f64 - c[k] * c[k]);
        (v, v_err, c, var)
    }

    #[test]
    fn thesis_angular_particle_against_monte_carlo() {
        let t = ClumpTemplate::thesis_angular();
        let s = ClumpShape::new(t.clone()).unwrap();
        let (v, v_err, c, var) = monte_carlo(&t, 2_000_000);
        let p = &s.properties;
        assert!((p.volume - v).abs() < 4.0 * v_err, "volume {} vs Monte Carlo {v} ± {v_err}", p.volume);
        // The three spheres overlap: the union is smaller than three spheres.
        assert!(p.volume < 3.0 * PI / 6.0 && p.volume > PI / 6.0 * 1.5);
        for k in 0..3 {
            assert!((p.centroid[k] - c[k]).abs() < 2e-3, "centroid {:?} vs {c:?}", p.centroid);
        }
        // The template is symmetric about x = 1/2 and y = 0: the tensor is diagonal there.
        assert!((p.centroid[0] - 0.5).abs() < 1e-9 && p.centroid[1].abs() < 1e-12);
        // Diagonal of the inertia per unit volume against the Monte Carlo variances.
        let i_mc = [var[1] + var[2], var[0] + var[2], var[0] + var[1]];
        for (k, mc) in i_mc.iter().enumerate() {
            let rel = (p.inertia[k][k] / p.volume - mc).abs() / mc;
            assert!(rel < 3e-3, "I[{k}{k}]/V {} vs {mc}", p.inertia[k][k] / p.volume);
        }
        assert!(p.relative_error < 1e-4, "stated error {:e}", p.relative_error);
        // Principal frame: a proper rotation; the members in it reproduce the template.
        let back = s.member_position(2, p.centroid, quat::IDENTITY, 1.0);
        for (b, c) in back.iter().zip(t.spheres[2].center) {
            assert!((b - c).abs() < 1e-12);
        }
        // Scaled to the volume of a sphere of diameter 5 mm.
        let f = s.scale_for_volume(0.005);
        assert!((p.volume * f.powi(3) - PI / 6.0 * 0.005f64.powi(3)).abs() < 1e-20);
    }

    #[test]
    fn replacement_counts_round_half_up_and_choose_reproducibly() {
        let mut r = ClumpReplacement { seed: 3, ..ClumpReplacement::thesis_angular(0.25) };
        assert_eq!(r.count(10), 3); // 2.5 → 3, as App. A.4
        assert_eq!(r.count(9), 2); // 2.25 → 2
        r.fraction = 1.0;
        assert_eq!(r.count(6665), 6665);
        r.fraction = 0.3;
        let plan = r.plan(1000);
        assert_eq!(plan.iter().filter(|p| p.is_some()).count(), 300);
        assert_eq!(plan, r.plan(1000));
        r.seed = 4;
        assert_ne!(plan, r.plan(1000));
        r.fraction = 1.5;
        assert!(r.validate("clumps").unwrap_err().to_string().contains("clumps.fraction"));
        r.fraction = 0.5;
        r.template = "cube".into();
        let e = r.validate("clumps").unwrap_err().to_string();
        assert!(e.contains("clumps.template") && e.contains("thesis-angular"), "{e}");
        let t: ClumpReplacement = toml::from_str(
            "fraction = 1.0\ntemplate = \"pair\"\nspheres = [{ center = [0, 0, 0], radius = 0.5 }, { center = [0.6, 0, 0], radius = 0.5 }]",
        )
        .unwrap();
        assert_eq!(t.template("clumps").unwrap().spheres.len(), 2);
        t.validate("clumps").unwrap();
        // Postcard (checkpoints) reads back what it wrote.
        let bytes = postcard::to_allocvec(&t).unwrap();
        assert_eq!(postcard::from_bytes::<ClumpReplacement>(&bytes).unwrap(), t);
    }

    #[test]
    fn bad_templates_are_refused_with_their_field() {
        let mut t = two(1.5);
        let e = ClumpShape::new(t.clone()).unwrap_err().to_string();
        assert!(e.contains("spheres[1]") && e.contains("connected"), "{e}");
        t.spheres[1].center[0] = 0.5;
        t.spheres[0].radius = -1.0;
        let e = ClumpShape::new(t.clone()).unwrap_err().to_string();
        assert!(e.contains("spheres[0].radius"), "{e}");
        t.spheres[0].radius = f64::NAN;
        assert!(ClumpShape::new(t.clone()).is_err());
        t.spheres.clear();
        assert!(ClumpShape::new(t).unwrap_err().to_string().contains("member spheres"));
    }
}
