//! Partial parameter sets: one schema for every place where a user changes single parameters
//! of a preset — a `--params FILE.toml` of `granflow state`/`framework`, the
//! `[rheology.params]` table of an inclined-flow config, `--set` overrides and the Python
//! package. The keys are the field names of [`ParameterSet`] with its nested tables
//! (`critical_state.gamma`, `beta1.m2`, `mu_i.static_friction`, …), the same everywhere
//! (docs/models.md lists them with units and ranges).

use serde::{Deserialize, Serialize};

use crate::critical_state::Cibl;
use crate::error::{Result, RheologyError};
use crate::models::mu_i::MuI;
use crate::models::stress_coefficient::Beta1Params;
use crate::presets::ParameterSet;

/// Any subset of a preset's parameters. Tables (`critical_state`, `beta1`, `mu_i`, `cibl`) may
/// be partial when the preset has them, and must be complete otherwise.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParameterPatch {
    /// Replaces the set's `source` text (default: the preset's, marked "with overrides").
    pub source: Option<String>,
    /// v_s^m.
    pub max_solid_fraction: Option<f64>,
    /// ε, particle–particle.
    pub restitution: Option<f64>,
    /// e* (stress-coefficient).
    pub random_loose_void_ratio: Option<f64>,
    /// I*_cs (stress-coefficient).
    pub quasi_static_inertial_number: Option<f64>,
    /// A·D of Savage (1998).
    pub ad_product: Option<f64>,
    /// Γ, λ, μ_cs of the critical state line (Eq. 5.1).
    pub critical_state: Option<CriticalStatePatch>,
    /// m1…m5 of Eq. 6.15.
    pub beta1: Option<Beta1Patch>,
    /// μ(I) parameters (Jop et al. 2006).
    pub mu_i: Option<MuIPatch>,
    /// Collisional–intermediate boundary line (Eq. 5.3).
    pub cibl: Option<CiblPatch>,
}

/// `critical_state`: Γ, λ and the friction, as μ_cs or as the angle φ_cs (not both).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CriticalStatePatch {
    /// Γ, the void ratio of the CSL at unit stress (Eq. 5.1).
    pub gamma: Option<f64>,
    /// λ, the CSL's slope per decade (Eq. 5.1).
    pub lambda: Option<f64>,
    /// μ_cs = tan φ_cs.
    pub friction: Option<f64>,
    /// φ_cs in degrees, [0, 90) (sets μ_cs = tan φ_cs).
    pub friction_angle_deg: Option<f64>,
}

/// `beta1`: the constants of Eq. 6.15.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Beta1Patch {
    /// m1.
    pub m1: Option<f64>,
    /// m2.
    pub m2: Option<f64>,
    /// m3.
    pub m3: Option<f64>,
    /// m4.
    pub m4: Option<f64>,
    /// m5.
    pub m5: Option<f64>,
}

/// `mu_i`: the μ(I) rheology of Jop et al. (2006) with a linear φ(I).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MuIPatch {
    /// μ_s.
    pub static_friction: Option<f64>,
    /// μ_2.
    pub limit_friction: Option<f64>,
    /// I_0.
    pub reference_inertial_number: Option<f64>,
    /// φ_max of the dilatancy law.
    pub max_solid_fraction: Option<f64>,
    /// φ_min of the dilatancy law.
    pub min_solid_fraction: Option<f64>,
}

/// `cibl`: Ω and κ of Eq. 5.3.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CiblPatch {
    /// Ω.
    pub omega: Option<f64>,
    /// κ.
    pub kappa: Option<f64>,
}

/// The overriding value, else the base value, else an error naming the key.
/// Largest `beta1.m5` a patch may set. m5 is the void-ratio scale of the frictional term
/// m4 exp((e* − e)/m5) of Eq. 6.15 (0.027–0.035 in the thesis's sets); at m5 = 10, above any
/// granular void ratio, that term is already constant to within e/m5 over every packing, and
/// a larger m5 is a typing error.
pub const MAX_BETA1_M5: f64 = 10.0;

fn pick(key: &str, patch: Option<f64>, base: Option<f64>, preset: &str) -> Result<f64> {
    patch.or(base).ok_or_else(|| RheologyError::InvalidPatch {
        key: key.into(),
        reason: format!("not set by preset {preset}; a table that the preset lacks must give every key"),
    })
}

impl ParameterPatch {
    /// True when the patch changes nothing.
    pub fn is_empty(&self) -> bool {
        *self == Self::default()
    }

    /// Applies the overrides to `set` (from preset `preset`, named in errors). The parameters'
    /// ranges are checked when a model is built from the set.
    pub fn apply(&self, set: &mut ParameterSet, preset: &str) -> Result<()> {
        if let Some(s) = &self.source {
            set.source = s.clone();
        } else {
            set.source = format!("{} (with overrides)", set.source);
        }
        if let Some(v) = self.max_solid_fraction {
            set.max_solid_fraction = v;
        }
        set.restitution = self.restitution.or(set.restitution);
        set.random_loose_void_ratio = self.random_loose_void_ratio.or(set.random_loose_void_ratio);
        set.quasi_static_inertial_number =
            self.quasi_static_inertial_number.or(set.quasi_static_inertial_number);
        set.ad_product = self.ad_product.or(set.ad_product);
        if let Some(c) = &self.critical_state {
            let csl = &mut set.critical_state;
            csl.gamma = c.gamma.unwrap_or(csl.gamma);
            csl.lambda = c.lambda.unwrap_or(csl.lambda);
            match (c.friction, c.friction_angle_deg) {
                (Some(_), Some(_)) => {
                    return Err(RheologyError::InvalidPatch {
                        key: "critical_state.friction_angle_deg".into(),
                        reason: "give critical_state.friction or critical_state.friction_angle_deg, not both"
                            .into(),
                    });
                }
                (Some(mu), None) => csl.friction = mu,
                (None, Some(deg)) => {
                    if !(0.0..90.0).contains(&deg) {
                        return Err(RheologyError::InvalidParameter {
                            name: "critical_state.friction_angle_deg",
                            value: deg,
                            range: "[0, 90) degrees".into(),
                        });
                    }
                    csl.friction = deg.to_radians().tan();
                }
                (None, None) => {}
            }
        }
        if let Some(b) = &self.beta1 {
            let base = set.beta1;
            set.beta1 = Some(Beta1Params {
                m1: pick("beta1.m1", b.m1, base.map(|x| x.m1), preset)?,
                m2: pick("beta1.m2", b.m2, base.map(|x| x.m2), preset)?,
                m3: pick("beta1.m3", b.m3, base.map(|x| x.m3), preset)?,
                m4: pick("beta1.m4", b.m4, base.map(|x| x.m4), preset)?,
                m5: pick("beta1.m5", b.m5, base.map(|x| x.m5), preset)?,
            });
            if let Some(m5) = b.m5
                && m5 > MAX_BETA1_M5
            {
                return Err(RheologyError::InvalidParameter {
                    name: "beta1.m5",
                    value: m5,
                    range: format!("(0, {MAX_BETA1_M5}]"),
                });
            }
        }
        if let Some(m) = &self.mu_i {
            // μ(I) falls back on Jop et al. (2006) when a set has no μ(I) table.
            let base = set.mu_i.unwrap_or(MuI::JOP_2006);
            set.mu_i = Some(MuI {
                static_friction: m.static_friction.unwrap_or(base.static_friction),
                limit_friction: m.limit_friction.unwrap_or(base.limit_friction),
                reference_inertial_number: m
                    .reference_inertial_number
                    .unwrap_or(base.reference_inertial_number),
                max_solid_fraction: m.max_solid_fraction.unwrap_or(base.max_solid_fraction),
                min_solid_fraction: m.min_solid_fraction.unwrap_or(base.min_solid_fraction),
            });
        }
        if let Some(c) = &self.cibl {
            let base = set.cibl;
            set.cibl = Some(Cibl {
                omega: pick("cibl.omega", c.omega, base.map(|x| x.omega), preset)?,
                kappa: pick("cibl.kappa", c.kappa, base.map(|x| x.kappa), preset)?,
            });
        }
        Ok(())
    }
}

/// The named preset with `patch` applied; errors name the preset or the key.
pub fn patched_preset(name: &str, patch: &ParameterPatch) -> Result<ParameterSet> {
    let mut set = crate::presets::preset(name).ok_or_else(|| RheologyError::InvalidPatch {
        key: "preset".into(),
        reason: format!(
            "unknown preset `{name}`; valid presets: {}",
            crate::presets::PRESET_NAMES.join(", ")
        ),
    })?;
    if !patch.is_empty() {
        patch.apply(&mut set, name)?;
    }
    Ok(set)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn friction_as_angle_or_coefficient_but_not_both() {
        let mut p = ParameterPatch {
            critical_state: Some(CriticalStatePatch { friction_angle_deg: Some(45.0), ..Default::default() }),
            ..Default::default()
        };
        let set = patched_preset("table-6.5", &p).unwrap();
        assert!((set.critical_state.friction - 1.0).abs() < 1e-15);
        p.critical_state.as_mut().unwrap().friction = Some(0.5);
        let err = patched_preset("table-6.5", &p).unwrap_err().to_string();
        assert!(err.contains("not both"), "{err}");
        p.critical_state = Some(CriticalStatePatch { friction_angle_deg: Some(95.0), ..Default::default() });
        let err = patched_preset("table-6.5", &p).unwrap_err().to_string();
        assert!(err.contains("critical_state.friction_angle_deg") && err.contains("[0, 90)"), "{err}");
    }

    #[test]
    fn an_empty_patch_leaves_the_preset_as_it_is() {
        let set = patched_preset("table-6.3", &ParameterPatch::default()).unwrap();
        assert_eq!(set, crate::presets::preset("table-6.3").unwrap());
        let err = patched_preset("table-9", &ParameterPatch::default()).unwrap_err().to_string();
        assert!(err.contains("valid presets: table-6.1"), "{err}");
    }
}
