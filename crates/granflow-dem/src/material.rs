//! Particle materials (species) and how two materials are mixed into one contact.
//!
//! Parameters live per species (MercuryDPM's species/interaction split); the contact
//! coefficients of each species pair are mixed once, when the simulation is built.

use serde::{Deserialize, Serialize};

use crate::error::{DemError, check_range};

/// Material of one particle species (SI units).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Solid density ρ, kg/m³, in (0, ∞).
    pub density: f64,
    /// Young's modulus E, Pa, in (0, ∞). Used by Hertz-Mindlin only.
    pub youngs_modulus: f64,
    /// Poisson's ratio ν, dimensionless, in [0, 0.5). Used by Hertz-Mindlin only.
    pub poisson_ratio: f64,
    /// Sliding friction coefficient μs at contacts, dimensionless, in [0, ∞).
    pub friction: f64,
    /// Normal restitution coefficient ε, dimensionless, in (0, 1]. Used by Hertz-Mindlin damping.
    pub restitution: f64,
}

impl Material {
    /// The polystyrene beads of thesis Table 3.1: ρ = 1095 kg/m³, E = 3.25 GPa, ν = 0.34,
    /// ε = 0.75, μs = 0.6 (also App. A.1).
    pub fn thesis_table_3_1() -> Self {
        Self {
            density: 1095.0,
            youngs_modulus: 3.25e9,
            poisson_ratio: 0.34,
            friction: 0.6,
            restitution: 0.75,
        }
    }

    /// Shear modulus G = E / (2(1 + ν)), Pa (isotropic elasticity; App. A.1 computes it so).
    pub fn shear_modulus(&self) -> f64 {
        self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))
    }

    /// Checks every field against its valid range; `name` prefixes the field names in errors.
    pub fn validate(&self, name: &str) -> Result<(), DemError> {
        // Upper bounds far beyond any granular material (osmium 2.26·10⁴ kg/m³, diamond
        // 1.2·10¹² Pa, friction coefficients of order 1) that still refuse a mistyped 1e308.
        check_range(&format!("{name}.density"), self.density, 0.0, MAX_DENSITY, true, false)?;
        check_range(
            &format!("{name}.youngs_modulus"),
            self.youngs_modulus,
            0.0,
            MAX_YOUNGS_MODULUS,
            true,
            false,
        )?;
        check_range(&format!("{name}.poisson_ratio"), self.poisson_ratio, 0.0, 0.5, false, true)?;
        check_range(&format!("{name}.friction"), self.friction, 0.0, MAX_FRICTION, false, false)?;
        check_range(&format!("{name}.restitution"), self.restitution, 0.0, 1.0, true, false)
    }
}

/// Largest density accepted, kg/m³.
pub const MAX_DENSITY: f64 = 1e6;
/// Largest Young's modulus accepted, Pa.
pub const MAX_YOUNGS_MODULUS: f64 = 1e14;
/// Largest friction coefficient accepted.
pub const MAX_FRICTION: f64 = 100.0;

/// How the elastic constants of two materials combine into one Hertz-Mindlin contact.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mixing {
    /// PFC3D (thesis Eq. 3.2b): arithmetic means ⟨G⟩, ⟨ν⟩; then E* = ⟨G⟩/(1−⟨ν⟩) and
    /// G* = ⟨G⟩/(2(2−⟨ν⟩)), which reproduce Eq. 3.2a exactly. For equal materials this is
    /// identical to [`Mixing::Hertz`].
    #[default]
    Pfc,
    /// Textbook Hertz/Mindlin (Johnson 1985, Eq. 4.22 and 7.32): 1/E* = Σ(1−ν²)/E,
    /// 1/G* = Σ(2−ν)/G.
    Hertz,
}

/// Effective elastic constants of a contact: E* and G* (Pa).
pub fn effective_moduli(a: &Material, b: Option<&Material>, mixing: Mixing) -> (f64, f64) {
    match (b, mixing) {
        // Rigid counterpart (a rigid wall): only the particle deforms.
        (None, _) => {
            let g = a.shear_modulus();
            (a.youngs_modulus / (1.0 - a.poisson_ratio * a.poisson_ratio), g / (2.0 - a.poisson_ratio))
        }
        (Some(b), Mixing::Pfc) => {
            let g = 0.5 * (a.shear_modulus() + b.shear_modulus());
            let nu = 0.5 * (a.poisson_ratio + b.poisson_ratio);
            (g / (1.0 - nu), g / (2.0 * (2.0 - nu)))
        }
        (Some(b), Mixing::Hertz) => {
            let e = 1.0
                / ((1.0 - a.poisson_ratio.powi(2)) / a.youngs_modulus
                    + (1.0 - b.poisson_ratio.powi(2)) / b.youngs_modulus);
            let g = 1.0
                / ((2.0 - a.poisson_ratio) / a.shear_modulus() + (2.0 - b.poisson_ratio) / b.shear_modulus());
            (e, g)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pfc_and_hertz_mixing_agree_for_equal_materials() {
        let m = Material::thesis_table_3_1();
        let (e1, g1) = effective_moduli(&m, Some(&m), Mixing::Pfc);
        let (e2, g2) = effective_moduli(&m, Some(&m), Mixing::Hertz);
        assert!((e1 / e2 - 1.0).abs() < 1e-14, "{e1} {e2}");
        assert!((g1 / g2 - 1.0).abs() < 1e-14, "{g1} {g2}");
    }

    #[test]
    fn validate_names_the_field() {
        let mut m = Material::thesis_table_3_1();
        m.poisson_ratio = 0.6;
        let e = m.validate("material").unwrap_err().to_string();
        assert!(e.contains("material.poisson_ratio") && e.contains("0.6"), "{e}");
    }
}
