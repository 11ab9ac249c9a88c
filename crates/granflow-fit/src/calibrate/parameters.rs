//! The parameters each model reads, under the keys of a `--params` file
//! ([`granflow_rheology::ParameterPatch`]), with their physical ranges and whether a fit frees
//! them by default.

use granflow_rheology::kinetic::DENSEST_PACKING;
use granflow_rheology::patch::MAX_BETA1_M5;
use granflow_rheology::{Beta1Params, ModelKind, MuI, ParameterSet};

/// One fittable parameter of a model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParameterSpec {
    /// Key as in a `--params` file (`restitution`, `beta1.m2`, `critical_state.gamma`, …).
    pub key: &'static str,
    /// Symbol and meaning, for reports.
    pub meaning: &'static str,
    /// Lowest value the model admits (exclusive), the default lower bound of a fit.
    pub lower: f64,
    /// Highest value the model admits (exclusive; may be +∞), the default upper bound.
    pub upper: f64,
    /// Whether a fit frees it unless told otherwise.
    pub free_by_default: bool,
    /// Another parameter that bounds this one from below (μ_2 ≥ μ_s of μ(I)).
    pub above: Option<&'static str>,
    /// Another parameter that bounds this one from above (φ_min < φ_max of μ(I)).
    pub below: Option<&'static str>,
    /// Whether the fit moves it on a logarithmic scale (parameters whose plausible values span
    /// decades: m1, m2, m4, I*_cs, I_0); its bounds are then both positive and finite.
    pub log_scale: bool,
}

const fn spec(key: &'static str, meaning: &'static str, lower: f64, upper: f64, free: bool) -> ParameterSpec {
    ParameterSpec {
        key,
        meaning,
        lower,
        upper,
        free_by_default: free,
        above: None,
        below: None,
        log_scale: false,
    }
}

/// A parameter fitted in its logarithm between two positive bounds.
const fn log_spec(
    key: &'static str,
    meaning: &'static str,
    lower: f64,
    upper: f64,
    free: bool,
) -> ParameterSpec {
    ParameterSpec { log_scale: true, ..spec(key, meaning, lower, upper, free) }
}

const VS_M: ParameterSpec =
    spec("max_solid_fraction", "v_s^m, maximum solid fraction (Eq. 6.2f)", 0.3, DENSEST_PACKING, true);
const EPS: ParameterSpec =
    spec("restitution", "ε, particle–particle restitution coefficient (Eq. 6.2e)", 0.01, 0.999, true);
const GAMMA: ParameterSpec =
    spec("critical_state.gamma", "Γ, CSL void ratio at σz = 1 Pa (Eq. 5.1, 6.7c)", 0.0, 5.0, true);
const LAMBDA: ParameterSpec =
    spec("critical_state.lambda", "λ, CSL slope per decade of σz (Eq. 5.1, 6.7c)", 1e-4, 1.0, true);
const MU_CS: ParameterSpec =
    spec("critical_state.friction", "μ_cs, critical-state friction coefficient (Eq. 6.3b)", 0.0, 3.0, true);

/// Stress-coefficient model (thesis Sec. 6.3, Table 6.3). Γ, λ, μ_cs and I*_cs are fixed by
/// default (Γ, λ, μ_cs come from the framework fit of the quasi-static points, Ch. 5). m1 and m4
/// are fixed by default because β1 − 1 = (m4/m2) exp((e*−e)/m5)/(m1/m2 + (γ̇d)^{m3}) (Eq. 6.15)
/// depends on m4 and m2 only through m4/m2, and on m1 only where m2 (γ̇d)^{m3} is not ≫ m1.
const STRESS_COEFFICIENT: [ParameterSpec; 12] = [
    VS_M,
    EPS,
    spec("random_loose_void_ratio", "e*, random loose packing void ratio (Eq. 6.10b, 6.15)", 0.2, 3.0, true),
    log_spec("beta1.m1", "m1 of β1 (Eq. 6.15)", 1e-8, 1e4, false),
    log_spec("beta1.m2", "m2 of β1 (Eq. 6.15), (m/s)^-m3", 1e-6, 1e8, true),
    spec("beta1.m3", "m3 of β1 (Eq. 6.15)", 0.0, 5.0, true),
    log_spec("beta1.m4", "m4 of β1 (Eq. 6.15)", 1e-6, 1e6, false),
    spec("beta1.m5", "m5 of β1 (Eq. 6.15)", 1e-4, MAX_BETA1_M5, true),
    spec("critical_state.gamma", GAMMA.meaning, GAMMA.lower, GAMMA.upper, false),
    spec("critical_state.lambda", LAMBDA.meaning, LAMBDA.lower, LAMBDA.upper, false),
    spec("critical_state.friction", MU_CS.meaning, MU_CS.lower, MU_CS.upper, false),
    log_spec(
        "quasi_static_inertial_number",
        "I*_cs, inertial number of the quasi-static–intermediate boundary (Eq. 6.16)",
        1e-12,
        1.0,
        false,
    ),
];

/// Savage (1982) and Louge (2003): Lun et al. (1984) kinetic theory plus the CSL (Eq. 6.1–6.3,
/// 6.5, Table 6.1).
const KINETIC_PLUS_CSL: [ParameterSpec; 5] = [VS_M, EPS, GAMMA, LAMBDA, MU_CS];

/// Savage (1998) (Eq. 6.4, Table 6.2): v_s^m of G, A·D, Γ, λ.
const SAVAGE_1998: [ParameterSpec; 4] = [
    VS_M,
    spec("ad_product", "A·D of Savage (1998); the bulk friction is √(AD) (Eq. 6.4c–d)", 0.0, 9.0, true),
    GAMMA,
    LAMBDA,
];

/// μ(I) with a linear dilatancy law (Jop, Forterre & Pouliquen 2006; GDR MiDi 2004).
const MU_I: [ParameterSpec; 5] = [
    spec("mu_i.static_friction", "μ_s, friction at I → 0 (Jop et al. 2006, Eq. 2)", 0.0, 3.0, true),
    ParameterSpec {
        above: Some("mu_i.static_friction"),
        ..spec("mu_i.limit_friction", "μ_2, friction at I → ∞ (Jop et al. 2006, Eq. 2)", 0.0, 3.0, true)
    },
    log_spec("mu_i.reference_inertial_number", "I_0 (Jop et al. 2006, Eq. 2)", 1e-6, 1e3, true),
    spec("mu_i.max_solid_fraction", "φ_max of the dilatancy law (GDR MiDi 2004)", 0.3, DENSEST_PACKING, true),
    ParameterSpec {
        below: Some("mu_i.max_solid_fraction"),
        ..spec(
            "mu_i.min_solid_fraction",
            "φ_min of the dilatancy law (GDR MiDi 2004)",
            0.0,
            DENSEST_PACKING,
            true,
        )
    },
];

/// The parameters a model reads, in report order.
pub fn model_parameters(kind: ModelKind) -> &'static [ParameterSpec] {
    match kind {
        ModelKind::StressCoefficient => &STRESS_COEFFICIENT,
        ModelKind::Savage1982 | ModelKind::Louge2003 => &KINETIC_PLUS_CSL,
        ModelKind::Savage1998 => &SAVAGE_1998,
        ModelKind::MuI => &MU_I,
    }
}

/// The value of `key` in a parameter set, as the model built from it would read it (`None` where
/// the set lacks the table: β1 of a set without one).
pub fn get(set: &ParameterSet, key: &str) -> Option<f64> {
    let b = set.beta1;
    let m = set.mu_i.unwrap_or(MuI::JOP_2006);
    Some(match key {
        "max_solid_fraction" => set.max_solid_fraction,
        "restitution" => set.restitution?,
        "random_loose_void_ratio" => set.random_loose_void_ratio?,
        "quasi_static_inertial_number" => set.quasi_static_inertial_number?,
        "ad_product" => set.ad_product.unwrap_or(set.critical_state.friction.powi(2)),
        "critical_state.gamma" => set.critical_state.gamma,
        "critical_state.lambda" => set.critical_state.lambda,
        "critical_state.friction" => set.critical_state.friction,
        "beta1.m1" => b?.m1,
        "beta1.m2" => b?.m2,
        "beta1.m3" => b?.m3,
        "beta1.m4" => b?.m4,
        "beta1.m5" => b?.m5,
        "mu_i.static_friction" => m.static_friction,
        "mu_i.limit_friction" => m.limit_friction,
        "mu_i.reference_inertial_number" => m.reference_inertial_number,
        "mu_i.max_solid_fraction" => m.max_solid_fraction,
        "mu_i.min_solid_fraction" => m.min_solid_fraction,
        _ => return None,
    })
}

/// Sets `key` in a parameter set; `false` for an unknown key or a β1 key of a set without β1.
pub fn set(set: &mut ParameterSet, key: &str, value: f64) -> bool {
    let beta1 = |set: &mut ParameterSet, f: &dyn Fn(&mut Beta1Params)| match set.beta1.as_mut() {
        Some(b) => {
            f(b);
            true
        }
        None => false,
    };
    let mut mu_i = |f: &dyn Fn(&mut MuI)| {
        let m = set.mu_i.get_or_insert(MuI::JOP_2006);
        f(m);
        true
    };
    match key {
        "mu_i.static_friction" => return mu_i(&|m| m.static_friction = value),
        "mu_i.limit_friction" => return mu_i(&|m| m.limit_friction = value),
        "mu_i.reference_inertial_number" => return mu_i(&|m| m.reference_inertial_number = value),
        "mu_i.max_solid_fraction" => return mu_i(&|m| m.max_solid_fraction = value),
        "mu_i.min_solid_fraction" => return mu_i(&|m| m.min_solid_fraction = value),
        _ => {}
    }
    match key {
        "max_solid_fraction" => set.max_solid_fraction = value,
        "restitution" => set.restitution = Some(value),
        "random_loose_void_ratio" => set.random_loose_void_ratio = Some(value),
        "quasi_static_inertial_number" => set.quasi_static_inertial_number = Some(value),
        "ad_product" => set.ad_product = Some(value),
        "critical_state.gamma" => set.critical_state.gamma = value,
        "critical_state.lambda" => set.critical_state.lambda = value,
        "critical_state.friction" => set.critical_state.friction = value,
        "beta1.m1" => return beta1(set, &|b| b.m1 = value),
        "beta1.m2" => return beta1(set, &|b| b.m2 = value),
        "beta1.m3" => return beta1(set, &|b| b.m3 = value),
        "beta1.m4" => return beta1(set, &|b| b.m4 = value),
        "beta1.m5" => return beta1(set, &|b| b.m5 = value),
        _ => return false,
    }
    true
}
