//! What `granflow state` and `granflow framework` share: the model flags, the `--params` TOML
//! file that overrides a preset, and the record of one evaluated state (its JSON keys and CSV
//! cells).

use std::path::PathBuf;

use anyhow::{Context, bail};
use granflow_rheology::presets::{PRESET_NAMES, preset};
use granflow_rheology::{
    ModelKind, ModelState, ParameterPatch, ParameterSet, Rheology, inertial_number, inverse_savage_number,
};
use serde::Serialize;

use crate::settings::{apply_sets, from_table, read_config};

/// Flags that choose the parameters and the material, shared by the rheology commands.
#[derive(Debug, Clone, clap::Args)]
pub struct ModelArgs {
    /// Named parameter set: table-6.1 (Savage 1982, Louge 2003), table-6.2 (Savage 1998),
    /// table-6.3 (stress-coefficient), table-6.4…6.6 (inclined-flow sets), jop-2006 (μ(I)).
    #[arg(long, value_name = "NAME")]
    pub preset: String,
    /// TOML file whose keys override the preset (same names as the preset's fields, see
    /// docs/models.md; unknown keys are errors).
    #[arg(long, value_name = "FILE.toml")]
    pub params: Option<PathBuf>,
    /// Override one parameter: KEY=VALUE with KEY as in a --params file (e.g.
    /// `--set beta1.m2=300`, `--set critical_state.gamma=0.9`); applied after --params.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Particle density ρ in kg/m³.
    #[arg(long, default_value_t = 1095.0, value_name = "KG_PER_M3", allow_negative_numbers = true)]
    pub density: f64,
    /// Mean particle diameter d in m; the states depend on γ̇d only (docs/thesis-conventions.md,
    /// "Shear rate and diameter enter as γ̇d"), d converts γ̇d to the shear rate γ̇ = γ̇d/d reported
    /// beside it.
    #[arg(long, default_value_t = 0.04, value_name = "M", allow_negative_numbers = true)]
    pub diameter: f64,
}

impl ModelArgs {
    /// Checks ρ and d (finite, > 0), naming the flag and the valid range.
    pub fn check_material(&self) -> anyhow::Result<()> {
        positive("--density", self.density, "kg/m³")?;
        positive("--diameter", self.diameter, "m")
    }

    /// The parameter patch of `--params` and `--set`.
    pub fn patch(&self) -> anyhow::Result<ParameterPatch> {
        match &self.params {
            Some(path) => read_config(path, &self.set),
            None => {
                let mut table = toml::Table::new();
                apply_sets(&mut table, &self.set)?;
                from_table(table).context("--set")
            }
        }
    }

    /// The preset with the `--params` and `--set` overrides applied.
    pub fn parameter_set(&self) -> anyhow::Result<ParameterSet> {
        if preset(&self.preset).is_none() {
            bail!("unknown preset `{}`; valid presets: {}", self.preset, PRESET_NAMES.join(", "));
        }
        let patch = self.patch()?;
        let mut set = preset(&self.preset).context("preset")?;
        if self.params.is_some() || !patch.is_empty() {
            patch.apply(&mut set, &self.preset).with_context(|| match &self.params {
                Some(p) => format!("applying {}", p.display()),
                None => "applying --set".to_string(),
            })?;
        }
        Ok(set)
    }

    /// Builds one model from the parameter set, with a message naming the model and the preset.
    pub fn build(&self, set: &ParameterSet, kind: ModelKind) -> anyhow::Result<Rheology> {
        set.build(kind).with_context(|| {
            let params = self.params.as_ref().map(|p| format!(" with {}", p.display())).unwrap_or_default();
            format!("building model {kind} from preset {}{params}", self.preset)
        })
    }
}

/// Errors unless `value` is finite and positive.
pub fn positive(flag: &str, value: f64, unit: &str) -> anyhow::Result<()> {
    if !(value.is_finite() && value > 0.0) {
        bail!("{flag} = {value} is outside its valid range (0, ∞) {unit}");
    }
    Ok(())
}

/// Parses a model name for clap.
pub fn parse_model(s: &str) -> Result<ModelKind, String> {
    s.parse()
}

/// Reads a `--params` file (for tests of the parser alone).
#[cfg(test)]
fn read_params(path: &std::path::Path) -> anyhow::Result<ParameterPatch> {
    read_config(path, &[])
}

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
    /// Number of [`granflow_rheology::StateFlag`]s raised on the state (not serialised; they are
    /// in `notes`).
    #[serde(skip)]
    pub flags: usize,
}

/// Header of `framework.csv` (the columns documented in docs/models.md, "Output").
pub const CSV_HEADER: [&str; 15] = [
    "model", "e", "gd", "sigma_z", "tau_xz", "mu", "T", "I", "F1", "e_cs", "beta1", "beta2", "beta3",
    "regime", "note",
];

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

    /// The CSV cells in the order of [`CSV_HEADER`].
    pub fn csv_cells(&self) -> [String; 15] {
        use crate::output::cell;
        [
            self.model.to_string(),
            cell(Some(self.e)),
            cell(Some(self.gd)),
            cell(self.sigma_z),
            cell(self.tau_xz),
            cell(self.mu),
            cell(self.temperature),
            cell(self.inertial_number),
            cell(self.f1),
            cell(self.e_cs),
            cell(self.beta1),
            cell(self.beta2),
            cell(self.beta3),
            self.regime.unwrap_or_default().to_string(),
            self.notes.join("; "),
        ]
    }

    /// Whether the state is valid (has a σz).
    pub fn is_valid(&self) -> bool {
        self.sigma_z.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(preset: &str, params: Option<PathBuf>) -> ModelArgs {
        ModelArgs { preset: preset.into(), params, set: Vec::new(), density: 1095.0, diameter: 0.04 }
    }

    #[test]
    fn params_file_overrides_and_rejects_unknown_keys() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("p.toml");
        std::fs::write(&p, "restitution = 0.75\n[critical_state]\nfriction = 0.4\n[beta1]\nm2 = 100.0\n")
            .expect("write");
        let set = args("table-6.3", Some(p.clone())).parameter_set().expect("set");
        assert_eq!(set.restitution, Some(0.75));
        assert_eq!(set.critical_state.friction, 0.4);
        assert_eq!(set.critical_state.gamma, 0.85);
        assert_eq!(set.beta1.map(|b| (b.m1, b.m2)), Some((0.01, 100.0)));
        std::fs::write(&p, "[critical_state]\nfricton = 0.4\n").expect("write");
        let err =
            format!("{:#}", args("table-6.3", Some(p.clone())).parameter_set().expect_err("unknown key"));
        assert!(err.contains("fricton"), "{err}");
        // A partial table the preset lacks names the missing key.
        std::fs::write(&p, "[beta1]\nm1 = 0.01\n").expect("write");
        let err = format!("{:#}", args("table-6.1", Some(p.clone())).parameter_set().expect_err("partial"));
        assert!(err.contains("beta1.m2"), "{err}");
        assert!(read_params(&p).is_ok());
    }

    #[test]
    fn unknown_preset_lists_the_valid_ones() {
        let err = format!("{:#}", args("table-9", None).parameter_set().expect_err("unknown"));
        assert!(err.contains("table-9") && err.contains("table-6.3"), "{err}");
    }

    #[test]
    fn records_of_invalid_and_inapplicable_states_say_why() {
        let set = preset("table-6.1").expect("preset");
        let m = set.build(ModelKind::Savage1982).expect("model");
        let bad = StateRecord::evaluate(&m, 0.6, 1.0, 1095.0, 0.04);
        assert!(!bad.is_valid() && bad.notes[0].contains("void_ratio"), "{:?}", bad.notes);
        let cells = bad.csv_cells();
        assert!(cells[3].is_empty() && cells[13].is_empty() && cells[14].contains("void_ratio"));
        let good = StateRecord::evaluate(&m, 0.8, 1.0, 1095.0, 0.04);
        assert!(good.is_valid() && good.f1.is_none());
        assert!(good.notes.iter().any(|n| n.contains("stress-coefficient model only")));
        assert_eq!(good.shear_rate, 25.0);
    }
}
