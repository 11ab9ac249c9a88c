//! Named parameter sets with their source, and building any model from one.
//!
//! | name | source | used for |
//! |---|---|---|
//! | `table-6.1` | thesis Table 6.1 (+ CIBL of Sec. 5.2.1) | Savage (1982), Louge (2003) framework predictions |
//! | `table-6.2` | thesis Table 6.2 (+ CIBL) | Savage (1998) framework predictions |
//! | `table-6.3` | thesis Table 6.3 (+ CIBL) | stress-coefficient framework predictions |
//! | `table-6.4` | thesis Table 6.4 (Γ = 0.9, printed "0.0") | inclined flow, Silbert et al. (2001), rough base |
//! | `table-6.5` | thesis Table 6.5 | inclined flow, 4 mm beads, flat-frictional base |
//! | `table-6.6` | thesis Table 6.6 | inclined flow, 4 cm beads, flat-frictional base |
//! | `jop-2006` | Jop, Forterre & Pouliquen (2006) | μ(I) only |
//!
//! Table 6.4 prints Γ as "0.0"; the preset takes 0.9 (docs/thesis-conventions.md, "Γ of Table 6.4").
//!
//! A set holds the union of every model's parameters; [`ParameterSet::build`] takes what a model
//! needs and says which parameter is missing otherwise. Friction angles of the tables (φ_cs) are
//! stored as μ_cs = tan φ_cs. The boundary parameters of Tables 6.4–6.6 (specularity, wall
//! restitution, base friction, angle, H/d) belong to the inclined-flow configs, not here.

use serde::{Deserialize, Serialize};

use crate::error::{Result, RheologyError};
use crate::{
    Beta1Params, Cibl, CriticalStateLine, KineticParams, Louge2003, ModelKind, MuI, Rheology, Savage1982,
    Savage1998, StressCoefficient,
};

/// The union of every model's parameters (see the module docs for which model uses which).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParameterSet {
    /// Where the numbers come from.
    pub source: String,
    /// v_s^m, dimensionless (all kinetic-theory models; Savage 1998's G).
    pub max_solid_fraction: f64,
    /// ε, dimensionless (Savage 1982, Louge 2003, stress-coefficient).
    pub restitution: Option<f64>,
    /// Γ, λ, μ_cs of the critical state line.
    pub critical_state: CriticalStateLine,
    /// e* (stress-coefficient).
    pub random_loose_void_ratio: Option<f64>,
    /// I*_cs (stress-coefficient).
    pub quasi_static_inertial_number: Option<f64>,
    /// m1…m5 of Eq. 6.15 (stress-coefficient).
    pub beta1: Option<Beta1Params>,
    /// A·D of Savage (1998); defaults to μ_cs² (so that Savage 1998's friction √(AD) is μ_cs).
    pub ad_product: Option<f64>,
    /// μ(I) parameters (required by `mu-i`: preset `jop-2006`, or `mu_i.*` keys of a patch,
    /// whose missing keys take [`MuI::JOP_2006`]'s values).
    pub mu_i: Option<MuI>,
    /// Collisional–intermediate boundary line (framework plots and regime checks).
    pub cibl: Option<Cibl>,
}

/// Names of every preset.
pub const PRESET_NAMES: [&str; 7] =
    ["table-6.1", "table-6.2", "table-6.3", "table-6.4", "table-6.5", "table-6.6", "jop-2006"];

/// CIBL of thesis Sec. 5.2.1: Ω = 0.85, κ = 0.005 (estimated from Fig. 5.2b).
const THESIS_CIBL: Cibl = Cibl { omega: 0.85, kappa: 0.005 };

fn tan_deg(deg: f64) -> f64 {
    deg.to_radians().tan()
}

/// The named parameter set, or `None` for an unknown name.
pub fn preset(name: &str) -> Option<ParameterSet> {
    let framework_csl = CriticalStateLine { gamma: 0.85, lambda: 0.027, friction: 0.34 };
    let incline_beta1 = Beta1Params { m1: 0.01, m2: 250.0, m3: 0.5, m4: 1.0, m5: 0.035 };
    let incline = |source: &str, restitution: f64, phi_cs_deg: f64| ParameterSet {
        source: source.into(),
        max_solid_fraction: 0.61,
        restitution: Some(restitution),
        critical_state: CriticalStateLine { gamma: 0.9, lambda: 0.035, friction: tan_deg(phi_cs_deg) },
        random_loose_void_ratio: Some(0.9),
        quasi_static_inertial_number: Some(1e-5),
        beta1: Some(incline_beta1),
        ad_product: None,
        mu_i: None,
        cibl: None,
    };
    let set = match name {
        "table-6.1" => ParameterSet {
            source: "thesis Table 6.1 (Savage 1982 / Louge 2003), CIBL of Sec. 5.2.1".into(),
            max_solid_fraction: 0.61,
            restitution: Some(0.81),
            critical_state: framework_csl,
            random_loose_void_ratio: None,
            quasi_static_inertial_number: None,
            beta1: None,
            ad_product: None,
            mu_i: None,
            cibl: Some(THESIS_CIBL),
        },
        "table-6.2" => ParameterSet {
            source:
                "thesis Table 6.2 (Savage 1998: v_s^m 0.65, φ_cs 23°, A·D = tan²φ_cs), CIBL of Sec. 5.2.1"
                    .into(),
            max_solid_fraction: 0.65,
            restitution: None,
            critical_state: CriticalStateLine { gamma: 0.85, lambda: 0.027, friction: tan_deg(23.0) },
            random_loose_void_ratio: None,
            quasi_static_inertial_number: None,
            beta1: None,
            ad_product: None,
            mu_i: None,
            cibl: Some(THESIS_CIBL),
        },
        "table-6.3" => ParameterSet {
            source: "thesis Table 6.3 (stress-coefficient model), CIBL of Sec. 5.2.1".into(),
            max_solid_fraction: 0.61,
            restitution: Some(0.81),
            critical_state: framework_csl,
            random_loose_void_ratio: Some(0.85),
            quasi_static_inertial_number: Some(1e-5),
            beta1: Some(Beta1Params { m1: 0.01, m2: 250.0, m3: 0.5, m4: 1.0, m5: 0.027 }),
            ad_product: None,
            mu_i: None,
            cibl: Some(THESIS_CIBL),
        },
        "table-6.4" => {
            incline("thesis Table 6.4 (Silbert et al. 2001 case; Γ = 0.9, printed 0.0)", 0.6, 24.5)
        }
        "table-6.5" => incline("thesis Table 6.5 (4 mm beads, flat-frictional base)", 0.65, 22.5),
        "table-6.6" => incline("thesis Table 6.6 (4 cm beads, flat-frictional base)", 0.7, 22.5),
        "jop-2006" => ParameterSet {
            source: "Jop, Forterre & Pouliquen (2006) glass beads; dilatancy φ_max 0.6, φ_min 0.4".into(),
            max_solid_fraction: 0.6,
            restitution: None,
            critical_state: CriticalStateLine {
                gamma: 0.85,
                lambda: 0.027,
                friction: MuI::JOP_2006.static_friction,
            },
            random_loose_void_ratio: None,
            quasi_static_inertial_number: None,
            beta1: None,
            ad_product: None,
            mu_i: Some(MuI::JOP_2006),
            cibl: None,
        },
        _ => return None,
    };
    Some(set)
}

fn missing(name: &'static str, kind: ModelKind) -> RheologyError {
    RheologyError::InvalidParameter { name, value: f64::NAN, range: format!("(required by {kind}; not set)") }
}

impl ParameterSet {
    /// Builds and validates a model from this set.
    pub fn build(&self, kind: ModelKind) -> Result<Rheology> {
        let kinetic = || -> Result<KineticParams> {
            Ok(KineticParams {
                max_solid_fraction: self.max_solid_fraction,
                restitution: self.restitution.ok_or_else(|| missing("restitution", kind))?,
            })
        };
        let model = match kind {
            ModelKind::Savage1982 => {
                Rheology::Savage1982(Savage1982 { kinetic: kinetic()?, critical_state: self.critical_state })
            }
            ModelKind::Louge2003 => {
                Rheology::Louge2003(Louge2003 { kinetic: kinetic()?, critical_state: self.critical_state })
            }
            ModelKind::Savage1998 => Rheology::Savage1998(Savage1998 {
                max_solid_fraction: self.max_solid_fraction,
                ad_product: self.ad_product.unwrap_or(self.critical_state.friction.powi(2)),
                gamma: self.critical_state.gamma,
                lambda: self.critical_state.lambda,
            }),
            ModelKind::StressCoefficient => Rheology::StressCoefficient(StressCoefficient {
                kinetic: kinetic()?,
                critical_state: self.critical_state,
                random_loose_void_ratio: self
                    .random_loose_void_ratio
                    .ok_or_else(|| missing("random_loose_void_ratio", kind))?,
                quasi_static_inertial_number: self
                    .quasi_static_inertial_number
                    .ok_or_else(|| missing("quasi_static_inertial_number", kind))?,
                beta1: self.beta1.ok_or_else(|| missing("beta1", kind))?,
            }),
            // No silent fallback: a set without μ(I) parameters (e.g. table-6.1) must not
            // build Jop et al.'s under its own name.
            ModelKind::MuI => Rheology::MuI(self.mu_i.ok_or_else(|| missing("mu_i", kind))?),
        };
        model.validate()?;
        if let Some(c) = &self.cibl {
            c.validate()?;
        }
        Ok(model)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_builds_the_models_it_is_for() {
        let pairs = [
            ("table-6.1", ModelKind::Savage1982),
            ("table-6.1", ModelKind::Louge2003),
            ("table-6.2", ModelKind::Savage1998),
            ("table-6.3", ModelKind::StressCoefficient),
            ("table-6.3", ModelKind::Savage1982),
            ("table-6.4", ModelKind::StressCoefficient),
            ("table-6.5", ModelKind::StressCoefficient),
            ("table-6.6", ModelKind::StressCoefficient),
            ("jop-2006", ModelKind::MuI),
        ];
        for (name, kind) in pairs {
            let set = preset(name).expect(name);
            set.build(kind).unwrap_or_else(|e| panic!("{name} {kind}: {e}"));
        }
        for name in PRESET_NAMES {
            assert!(preset(name).is_some(), "{name}");
        }
        assert!(preset("table-9.9").is_none());
    }

    #[test]
    fn missing_parameters_are_named() {
        let err = preset("table-6.2").unwrap().build(ModelKind::Savage1982).unwrap_err().to_string();
        assert!(err.contains("restitution") && err.contains("savage1982"), "{err}");
        let err = preset("table-6.1").unwrap().build(ModelKind::StressCoefficient).unwrap_err().to_string();
        assert!(err.contains("random_loose_void_ratio"), "{err}");
        // μ(I) from a set that has no μ(I) parameters: an error, not Jop et al. (2006) under the
        // set's name.
        let err = preset("table-6.1").unwrap().build(ModelKind::MuI).unwrap_err().to_string();
        assert!(err.contains("mu_i") && err.contains("mu-i"), "{err}");
    }

    #[test]
    fn table_6_2_friction_is_tan_23_degrees() {
        match preset("table-6.2").unwrap().build(ModelKind::Savage1998).unwrap() {
            Rheology::Savage1998(m) => {
                approx::assert_relative_eq!(m.friction_coefficient(), tan_deg(23.0), max_relative = 1e-15)
            }
            other => panic!("{other:?}"),
        }
    }
}
