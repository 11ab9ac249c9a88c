//! The record of one evaluated state: every quantity `granflow state --json` prints and a row
//! of `framework.csv` holds, with `None` where a model does not define it and notes saying why.
//! The command-line tool and the Python package both build it, so their keys agree.

use serde::Serialize;

use crate::{ModelKind, ModelState, Rheology, inertial_number, inverse_savage_number};

/// One evaluated state, as written by `granflow state --json` and as one row of
/// `framework.csv`. Quantities a model does not define, or that an invalid state lacks, are
/// `None` (omitted from JSON, empty CSV cells); `notes` says why.
#[derive(Debug, Clone, Serialize)]
pub struct StateRecord {
    /// Model name.
    pub model: &'static str,
    /// Void ratio e.
    pub e: f64,
    /// Characteristic shear velocity γ̇d, m/s.
    pub gd: f64,
    /// Shear rate γ̇ = γ̇d/d, 1/s.
    pub shear_rate: f64,
    /// Vertical normal stress σz, Pa.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sigma_z: Option<f64>,
    /// Shear stress τxz, Pa.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tau_xz: Option<f64>,
    /// Bulk friction coefficient μ = τxz/σz.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mu: Option<f64>,
    /// Granular temperature T, m²/s² (null for μ(I), which has none).
    #[serde(rename = "T")]
    pub temperature: Option<f64>,
    /// Inertial number I = γ̇d √(ρ/σz).
    #[serde(rename = "I", skip_serializing_if = "Option::is_none")]
    pub inertial_number: Option<f64>,
    /// Inverse Savage number σz/(ρ (γ̇d)²).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub inverse_savage_number: Option<f64>,
    /// Flow regime.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub regime: Option<&'static str>,
    /// σz^{k/c}/σz.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub collisional_share: Option<f64>,
    /// Frictional part of σz, Pa.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sigma_z_frictional: Option<f64>,
    /// Kinetic/collisional part of σz, Pa.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sigma_z_collisional: Option<f64>,
    /// Frictional part of τxz, Pa.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tau_xz_frictional: Option<f64>,
    /// Kinetic/collisional part of τxz, Pa.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tau_xz_collisional: Option<f64>,
    /// F1 (stress-coefficient model).
    #[serde(rename = "F1", skip_serializing_if = "Option::is_none")]
    pub f1: Option<f64>,
    /// e_cs (stress-coefficient model).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub e_cs: Option<f64>,
    /// β1.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub beta1: Option<f64>,
    /// β2.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub beta2: Option<f64>,
    /// β3.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub beta3: Option<f64>,
    /// Why cells are empty, and flags on valid states (e_cs < e_m: docs/thesis-conventions.md,
    /// "Cluster void ratio below e_m").
    pub notes: Vec<String>,
    /// Number of [`crate::StateFlag`]s raised on the state (not serialised; they are
    /// in `notes`).
    #[serde(skip)]
    pub flags: usize,
}

impl StateRecord {
    /// The record of `model` at (e, γ̇d): the state, or the error in `notes` with empty values.
    pub fn evaluate(model: &Rheology, e: f64, gd: f64, density: f64, diameter: f64) -> Self {
        let mut rec = Self::empty(model.kind(), e, gd, diameter);
        match model.state(e, gd, density) {
            Ok(s) => rec.fill(model, &s, density),
            Err(err) => rec.notes.push(format!("invalid state: {err}")),
        }
        rec
    }

    /// A record at (e, γ̇d) with no values yet.
    pub fn empty(kind: ModelKind, e: f64, gd: f64, diameter: f64) -> Self {
        StateRecord {
            model: kind.name(),
            e,
            gd,
            shear_rate: gd / diameter,
            sigma_z: None,
            tau_xz: None,
            mu: None,
            temperature: None,
            inertial_number: None,
            inverse_savage_number: None,
            regime: None,
            collisional_share: None,
            sigma_z_frictional: None,
            sigma_z_collisional: None,
            tau_xz_frictional: None,
            tau_xz_collisional: None,
            f1: None,
            e_cs: None,
            beta1: None,
            beta2: None,
            beta3: None,
            notes: Vec::new(),
            flags: 0,
        }
    }

    /// Fills the values from a valid state.
    pub fn fill(&mut self, model: &Rheology, s: &ModelState<f64>, density: f64) {
        self.sigma_z = Some(s.sigma_z);
        self.tau_xz = Some(s.tau_xz);
        self.mu = Some(s.friction_coefficient());
        self.temperature = s.granular_temperature;
        self.inertial_number = Some(inertial_number(self.gd, density, s.sigma_z));
        self.inverse_savage_number = Some(inverse_savage_number(self.gd, density, s.sigma_z));
        self.regime = Some(s.regime.as_str());
        self.collisional_share = s.collisional_share();
        self.sigma_z_frictional = s.frictional_normal_stress;
        self.sigma_z_collisional = s.collisional_normal_stress;
        self.tau_xz_frictional = s.frictional_shear_stress;
        self.tau_xz_collisional = s.collisional_shear_stress;
        if let Some(c) = &s.coefficients {
            self.f1 = Some(c.collisional_fraction);
            self.e_cs = Some(c.critical_void_ratio);
            self.beta1 = Some(c.beta1);
            self.beta2 = Some(c.beta2);
            self.beta3 = Some(c.beta3);
        }
        if s.granular_temperature.is_none() {
            self.notes.push(format!("T: {} has no granular temperature", model.kind()));
        }
        match model {
            Rheology::StressCoefficient(m) if self.e >= m.random_loose_void_ratio => self.notes.push(format!(
                "e >= e* = {}: pure kinetic theory (F1 = 1, beta2 = 0; e_cs is the bound e* of Eq. 6.12b)",
                m.random_loose_void_ratio
            )),
            Rheology::StressCoefficient(_) => {}
            _ => self.notes.push(format!(
                "F1, e_cs, beta1-3: stress-coefficient model only, not {}",
                model.kind()
            )),
        }
        let flags = model.flags(s);
        self.flags = flags.len();
        self.notes.extend(flags.iter().map(|f| f.to_string()));
    }

    /// Whether the state is valid (has a σz).
    pub fn is_valid(&self) -> bool {
        self.sigma_z.is_some()
    }
}

/// The JSON object of one state as `granflow state --json` prints it (and the Python package's
/// `Model.state` returns): the record's keys, then the inputs.
#[derive(Serialize)]
pub struct StateJson<'a> {
    /// The state.
    #[serde(flatten)]
    pub record: &'a StateRecord,
    /// Preset name.
    pub preset: &'a str,
    /// Where the preset's numbers come from.
    pub source: &'a str,
    /// Particle density ρ, kg/m³.
    pub density: f64,
    /// Particle diameter d, m.
    pub diameter: f64,
}
