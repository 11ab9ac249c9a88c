//! Constitutive models of dry granular flow, from quasi-static (frictional) to collisional, as
//! evaluated and proposed in the thesis *High Stress Flow Behaviour and Constitutive Modeling of
//! Dry Granular Materials* (University of Alberta), Ch. 5–6.
//!
//! - [`kinetic`]: Lun et al. (1984) kinetic theory, g0…g5 (Eq. 6.2).
//! - [`critical_state`]: the critical state line (Eq. 5.1, 6.3, 6.7) and the CIBL (Eq. 5.3).
//! - [`models`]: Savage (1982), Savage (1998), Louge (2003), the thesis's stress-coefficient
//!   model (Eq. 6.6–6.17) and μ(I) (Jop et al. 2006).
//! - [`Rheology`]: one enum over all models with one interface: a homogeneous steady shear state at
//!   (void ratio e, shear velocity γ̇d, particle density ρ) gives σz, τxz, T, the parts and the
//!   regime ([`ModelState`]).
//! - [`presets`]: the named parameter sets of Tables 6.1–6.6.
//! - [`inverse`]: the inverses shear tests need: e from (σz, γ̇d) and γ̇d from (e, σz).
//!
//! Everything is generic over a dual-number type ([`Scalar`]), so derivatives of any output with
//! respect to e and γ̇d are exact (`num-dual`), including through the implicit roots (F1 of
//! Eq. 6.16, T of Eq. 6.5b). Homogeneous states depend on γ̇ and d only through γ̇d
//! (docs/thesis-conventions.md, "Shear rate and diameter enter as γ̇d").
//!
//! This crate does no I/O. See `docs/models.md` for the model cards.

pub mod critical_state;
pub mod error;
pub mod inverse;
pub mod kinetic;
pub mod models;
pub mod patch;
pub mod presets;
pub mod record;
pub mod relevance;
pub mod state;

use std::fmt;
use std::str::FromStr;

use num_dual::DualNum;
use serde::{Deserialize, Serialize};

pub use critical_state::{Cibl, CiblFit, CriticalStateLine, CslFit, LineFit, ShearPoint};
pub use error::{Result, RheologyError};
pub use inverse::{InverseSearch, ShearVelocitySolution, VoidRatioSolution};
pub use kinetic::KineticParams;
pub use models::louge2003::Louge2003;
pub use models::mu_i::MuI;
pub use models::savage1982::Savage1982;
pub use models::savage1998::Savage1998;
pub use models::stress_coefficient::{Beta1Params, StressCoefficient};
pub use patch::ParameterPatch;
pub use presets::ParameterSet;
pub use record::StateRecord;
pub use state::{
    ModelState, Regime, StateFlag, StressCoefficients, inertial_number, inverse_savage_number, savage_number,
};

/// The scalar type every model is generic over: `f64` or any `num-dual` number built on `f64`.
pub trait Scalar: DualNum<Primitive = f64> + Copy {}
impl<T: DualNum<Primitive = f64> + Copy> Scalar for T {}

/// Which model; parsed from the CLI/config names `savage1982`, `savage1998`, `louge2003`,
/// `stress-coefficient`, `mu-i`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ModelKind {
    /// Savage (1982) additive model.
    Savage1982,
    /// Savage (1998).
    Savage1998,
    /// Louge (2003) (frictional work produces fluctuation energy).
    Louge2003,
    /// The thesis's stress-coefficient model.
    StressCoefficient,
    /// μ(I) of Jop, Forterre & Pouliquen (2006) with a linear dilatancy law.
    MuI,
}

impl ModelKind {
    /// Every model, in the order used for tables.
    pub const ALL: [ModelKind; 5] = [
        ModelKind::Savage1982,
        ModelKind::Savage1998,
        ModelKind::Louge2003,
        ModelKind::StressCoefficient,
        ModelKind::MuI,
    ];

    /// The name used in configs, on the command line and in output.
    pub fn name(&self) -> &'static str {
        match self {
            ModelKind::Savage1982 => "savage1982",
            ModelKind::Savage1998 => "savage1998",
            ModelKind::Louge2003 => "louge2003",
            ModelKind::StressCoefficient => "stress-coefficient",
            ModelKind::MuI => "mu-i",
        }
    }
}

impl fmt::Display for ModelKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ModelKind {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        ModelKind::ALL.iter().copied().find(|k| k.name() == s).ok_or_else(|| {
            let names: Vec<_> = ModelKind::ALL.iter().map(|k| k.name()).collect();
            format!("unknown model `{s}`; valid models: {}", names.join(", "))
        })
    }
}

/// A constitutive model with its parameters: one interface for every model.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Rheology {
    /// Savage (1982).
    Savage1982(Savage1982),
    /// Savage (1998).
    Savage1998(Savage1998),
    /// Louge (2003).
    Louge2003(Louge2003),
    /// The thesis's stress-coefficient model.
    StressCoefficient(StressCoefficient),
    /// μ(I).
    MuI(MuI),
}

impl Rheology {
    /// Which model this is.
    pub fn kind(&self) -> ModelKind {
        match self {
            Rheology::Savage1982(_) => ModelKind::Savage1982,
            Rheology::Savage1998(_) => ModelKind::Savage1998,
            Rheology::Louge2003(_) => ModelKind::Louge2003,
            Rheology::StressCoefficient(_) => ModelKind::StressCoefficient,
            Rheology::MuI(_) => ModelKind::MuI,
        }
    }

    /// Checks every parameter of the model.
    pub fn validate(&self) -> Result<()> {
        match self {
            Rheology::Savage1982(m) => m.validate(),
            Rheology::Savage1998(m) => m.validate(),
            Rheology::Louge2003(m) => m.validate(),
            Rheology::StressCoefficient(m) => m.validate(),
            Rheology::MuI(m) => m.validate(),
        }
    }

    /// Homogeneous steady simple-shear state at void ratio e, characteristic shear velocity γ̇d
    /// (m/s) and particle density ρ (kg/m³).
    pub fn state<D: Scalar>(&self, void_ratio: D, shear_velocity: D, density: f64) -> Result<ModelState<D>> {
        match self {
            Rheology::Savage1982(m) => m.state(void_ratio, shear_velocity, density),
            Rheology::Savage1998(m) => m.state(void_ratio, shear_velocity, density),
            Rheology::Louge2003(m) => m.state(void_ratio, shear_velocity, density),
            Rheology::StressCoefficient(m) => m.state(void_ratio, shear_velocity, density),
            Rheology::MuI(m) => m.state(void_ratio, shear_velocity, density),
        }
    }

    /// Remarks on a valid state of this model (e_cs < e^m: docs/thesis-conventions.md, "Cluster void
    /// ratio below e_m"), empty for most states.
    pub fn flags(&self, state: &ModelState<f64>) -> Vec<StateFlag> {
        let mut flags = Vec::new();
        if let (Rheology::StressCoefficient(m), Some(c)) = (self, &state.coefficients) {
            let e_min = m.kinetic.min_void_ratio();
            if c.critical_void_ratio < e_min {
                flags.push(StateFlag::ClusterVoidRatioBelowMinimum {
                    critical_void_ratio: c.critical_void_ratio,
                    min_void_ratio: e_min,
                });
            }
        }
        flags
    }

    /// Minimum void ratio below which the model has no state (e^m of its packing limit).
    pub fn min_void_ratio(&self) -> f64 {
        match self {
            Rheology::Savage1982(m) => m.kinetic.min_void_ratio(),
            Rheology::Savage1998(m) => kinetic::void_ratio(m.max_solid_fraction),
            Rheology::Louge2003(m) => m.kinetic.min_void_ratio(),
            Rheology::StressCoefficient(m) => m.kinetic.min_void_ratio(),
            Rheology::MuI(m) => kinetic::void_ratio(m.max_solid_fraction),
        }
    }
}
