//! What `granflow state` and `granflow framework` share: the model flags, the `--params` TOML
//! file that overrides a preset, and the record of one evaluated state (its JSON keys and CSV
//! cells).

use std::path::PathBuf;

use anyhow::{Context, bail};
use granflow_rheology::presets::{PRESET_NAMES, preset};
pub use granflow_rheology::record::StateRecord;
use granflow_rheology::{ModelKind, ParameterPatch, ParameterSet, Rheology};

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

/// Header of `framework.csv` (the columns documented in docs/models.md, "Output").
pub const CSV_HEADER: [&str; 15] = [
    "model", "e", "gd", "sigma_z", "tau_xz", "mu", "T", "I", "F1", "e_cs", "beta1", "beta2", "beta3",
    "regime", "note",
];

/// The CSV cells of a record in the order of [`CSV_HEADER`].
pub fn csv_cells(r: &StateRecord) -> [String; 15] {
    use crate::output::cell;
    [
        r.model.to_string(),
        cell(Some(r.e)),
        cell(Some(r.gd)),
        cell(r.sigma_z),
        cell(r.tau_xz),
        cell(r.mu),
        cell(r.temperature),
        cell(r.inertial_number),
        cell(r.f1),
        cell(r.e_cs),
        cell(r.beta1),
        cell(r.beta2),
        cell(r.beta3),
        r.regime.unwrap_or_default().to_string(),
        r.notes.join("; "),
    ]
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
        let cells = csv_cells(&bad);
        assert!(cells[3].is_empty() && cells[13].is_empty() && cells[14].contains("void_ratio"));
        let good = StateRecord::evaluate(&m, 0.8, 1.0, 1095.0, 0.04);
        assert!(good.is_valid() && good.f1.is_none());
        assert!(good.notes.iter().any(|n| n.contains("stress-coefficient model only")));
        assert_eq!(good.shear_rate, 25.0);
    }
}
