//! Helpers shared by the integration tests: the thesis's models and finite differences.
#![allow(dead_code)]

use granflow_rheology::presets::preset;
use granflow_rheology::{ModelKind, Rheology, StressCoefficient};

/// Particle density of the thesis's polystyrene beads, kg/m³ (Table 3.1).
pub const RHO: f64 = 1095.0;

/// The shear velocities of the thesis's framework figures (Figs. 5.2–5.6, 6.1–6.3, 6.7), m/s.
pub const FRAMEWORK_GD: [f64; 7] = [0.0247, 0.247, 0.443, 1.0, 2.5, 5.0, 10.0];

/// Each model with the parameter set the thesis evaluated it with (Tables 6.1–6.3) and μ(I)
/// with Jop et al. (2006).
pub fn thesis_models() -> Vec<Rheology> {
    [
        ("table-6.1", ModelKind::Savage1982),
        ("table-6.2", ModelKind::Savage1998),
        ("table-6.1", ModelKind::Louge2003),
        ("table-6.3", ModelKind::StressCoefficient),
        ("jop-2006", ModelKind::MuI),
    ]
    .into_iter()
    .map(|(p, k)| preset(p).expect("preset").build(k).expect("model"))
    .collect()
}

/// One model from a preset.
pub fn model(preset_name: &str, kind: ModelKind) -> Rheology {
    preset(preset_name).expect("preset").build(kind).expect("model")
}

/// The stress-coefficient model of Table 6.3.
pub fn table_6_3() -> StressCoefficient {
    match model("table-6.3", ModelKind::StressCoefficient) {
        Rheology::StressCoefficient(m) => m,
        other => panic!("{other:?}"),
    }
}

/// Void ratios from `lo` to `hi` (inclusive) in `n` steps.
pub fn linspace(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (0..=n).map(|k| lo + (hi - lo) * k as f64 / n as f64).collect()
}

/// Central finite difference of `f` at `x` with step `h`.
pub fn central(f: impl Fn(f64) -> f64, x: f64, h: f64) -> f64 {
    (f(x + h) - f(x - h)) / (2.0 * h)
}
