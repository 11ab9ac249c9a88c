//! Relevance of rate-dependent (collisional) flow for flow-type landslides (thesis Ch. 4).
//!
//! The thesis turns homogeneous shear states into avalanche terms with two relations for dense
//! flow with a uniform density and a linear velocity profile (Sec. 4.3):
//!
//! - Eq. 4.1, the overburden: σz = ρ v̄_s g H, so the flow depth is H = σz/(ρ v̄_s g);
//! - Eq. 4.2, the shear rate of a linear profile whose mean velocity ū acts at mid-depth:
//!   γ̇ = ū/(H/2).
//!
//! At a given void ratio a model gives σz(γ̇d); eliminating H between Eq. 4.1 and 4.2 gives one
//! equation for the shear velocity, γ̇d · σz(e, γ̇d)/(ρ v_s g) = 2 d ū, whose root fixes the depth
//! H at which an avalanche of particles of diameter d flowing at mean velocity ū is in that state.
//! In pure collisional flow σz = ρ (g1 g2/g5)(γ̇d)² (Eq. 6.2a, 6.2n) and H ∝ (ū d)^{2/3}: one line
//! in the log H – log(ū d) plane of thesis Fig. 4.2b for every particle size.

use serde::Serialize;

use crate::Rheology;
use crate::error::{Bounds, Result, RheologyError, check_state};
use crate::kinetic::solid_fraction;
use crate::state::{Regime, inertial_number, inverse_savage_number};

/// An avalanche to assess: the material and how fast it flows.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Avalanche {
    /// Void ratio e of the flowing mass (the thesis assesses e = 0.995), dimensionless.
    pub void_ratio: f64,
    /// Mean particle diameter d, m, > 0.
    pub diameter: f64,
    /// Particle density ρ, kg/m³, > 0.
    pub density: f64,
    /// Depth-averaged flow velocity ū, m/s, > 0.
    pub mean_velocity: f64,
    /// Acceleration of gravity g, m/s², > 0.
    pub gravity: f64,
}

/// The homogeneous state an avalanche is in, and the flow depth that goes with it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct AvalancheState {
    /// Flow depth H = σz/(ρ v_s g) (Eq. 4.1), m.
    pub flow_depth: f64,
    /// Shear rate γ̇ = 2ū/H (Eq. 4.2), 1/s.
    pub shear_rate: f64,
    /// Characteristic shear velocity γ̇d, m/s.
    pub shear_velocity: f64,
    /// Vertical stress at the base σz, Pa.
    pub sigma_z: f64,
    /// Shear stress at the base τxz, Pa.
    pub tau_xz: f64,
    /// Bulk friction coefficient μ = τxz/σz.
    pub friction_coefficient: f64,
    /// Inertial number I = γ̇d √(ρ/σz).
    pub inertial_number: f64,
    /// Inverse Savage number σz/(ρ (γ̇d)²).
    pub inverse_savage: f64,
    /// Solid fraction v_s = 1/(1 + e).
    pub solid_fraction: f64,
    /// Flow regime of the state (rule of [`Regime`]).
    pub regime: Regime,
}

impl Avalanche {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        check_state("void_ratio", self.void_ratio, 0.0, f64::INFINITY, Bounds::Open, "")?;
        check_state("diameter", self.diameter, 0.0, f64::INFINITY, Bounds::Open, "m")?;
        check_state("density", self.density, 0.0, f64::INFINITY, Bounds::Open, "kg/m³")?;
        check_state("mean_velocity", self.mean_velocity, 0.0, f64::INFINITY, Bounds::Open, "m/s")?;
        check_state("gravity", self.gravity, 0.0, f64::INFINITY, Bounds::Open, "m/s²")
    }

    /// The state of this avalanche under `model`: the root γ̇d of
    /// γ̇d σz(e, γ̇d)/(ρ v_s g) = 2 d ū (Eq. 4.1–4.2), bracketed on a logarithmic scan of
    /// γ̇d ∈ [1e-8, 1e4] m/s (the first sign change) and refined by bisection in log γ̇d.
    pub fn state(&self, model: &Rheology) -> Result<AvalancheState> {
        self.validate()?;
        let v = solid_fraction(self.void_ratio);
        let target = 2.0 * self.diameter * self.mean_velocity;
        let weight = self.density * v * self.gravity;
        // F(γ̇d) = γ̇d H(γ̇d) − 2 d ū, with H = σz/(ρ v_s g): negative for small γ̇d.
        let f = |ln_gd: f64| -> Result<f64> {
            let gd = ln_gd.exp();
            let s = model.state(self.void_ratio, gd, self.density)?;
            Ok(gd * s.sigma_z / weight - target)
        };
        let (lo_end, hi_end) = (1e-8f64.ln(), 1e4f64.ln());
        let steps = 240;
        let mut prev: Option<(f64, f64)> = None;
        let mut bracket = None;
        let mut last_err = None;
        for k in 0..=steps {
            let x = lo_end + (hi_end - lo_end) * k as f64 / steps as f64;
            match f(x) {
                Ok(fx) => {
                    if fx >= 0.0 {
                        bracket = Some((prev.map_or(x, |p| p.0), x));
                        break;
                    }
                    prev = Some((x, fx));
                }
                Err(e) => {
                    // States can be undefined at some γ̇d (e.g. below the quasi-static boundary of the
                    // stress-coefficient model); keep scanning, report the last reason if nothing works.
                    prev = None;
                    last_err = Some(e);
                }
            }
        }
        let Some((mut a, mut b)) = bracket else {
            let reason = match last_err {
                Some(e) => format!("no γ̇d in [1e-8, 1e4] m/s gives the depth; last model error: {e}"),
                None => "γ̇d·σz/(ρ v_s g) stays below 2 d ū for every γ̇d up to 1e4 m/s".into(),
            };
            return Err(RheologyError::NoState {
                target: format!(
                    "mean velocity ū = {} m/s for d = {} m at e = {}",
                    self.mean_velocity, self.diameter, self.void_ratio
                ),
                reason,
            });
        };
        if a < b {
            for _ in 0..200 {
                let m = 0.5 * (a + b);
                if m <= a || m >= b {
                    break;
                }
                match f(m) {
                    Ok(fm) if fm < 0.0 => a = m,
                    _ => b = m,
                }
            }
        }
        let gd = b.exp();
        let s = model.state(self.void_ratio, gd, self.density)?;
        let flow_depth = s.sigma_z / weight;
        Ok(AvalancheState {
            flow_depth,
            shear_rate: gd / self.diameter,
            shear_velocity: gd,
            sigma_z: s.sigma_z,
            tau_xz: s.tau_xz,
            friction_coefficient: s.tau_xz / s.sigma_z,
            inertial_number: inertial_number(gd, self.density, s.sigma_z),
            inverse_savage: inverse_savage_number(gd, self.density, s.sigma_z),
            solid_fraction: v,
            regime: s.regime,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ModelKind;
    use crate::presets::preset;

    fn kinetic_theory() -> Rheology {
        // Table 6.1 kinetic theory (Savage 1982 has no frictional stress to speak of at e = 0.995:
        // σz^f = 10^{(0.85 − 0.995)/0.027} ≈ 4e-6 Pa).
        preset("table-6.1").unwrap().build(ModelKind::Savage1982).unwrap()
    }

    fn avalanche(d: f64, u: f64) -> Avalanche {
        Avalanche { void_ratio: 0.995, diameter: d, density: 1095.0, mean_velocity: u, gravity: 9.81 }
    }

    #[test]
    fn thesis_examples_of_section_4_3() {
        // Thesis Sec. 4.3 (read off Fig. 4.2b, DEM data at e = 0.995, polystyrene density): a 5 cm
        // rock avalanche at 40 m/s flows ~3 m deep; a 1 mm snow avalanche at 40 m/s only ~20 cm.
        // Kinetic theory with Table 6.1 sits 1–15 % above the DEM's Sa⁻¹ (tests/thesis_table_4_1.rs);
        // H ∝ (Sa⁻¹)^{1/3}, and "~" values read off a log plot: ±20 %.
        let m = kinetic_theory();
        let rock = avalanche(0.05, 40.0).state(&m).unwrap();
        let snow = avalanche(0.001, 40.0).state(&m).unwrap();
        assert!((rock.flow_depth - 3.0).abs() <= 0.6, "rock avalanche depth {} m", rock.flow_depth);
        assert!((snow.flow_depth - 0.20).abs() <= 0.04, "snow avalanche depth {} m", snow.flow_depth);
        assert_eq!(rock.regime, Regime::Collisional);
        // Eq. 4.2 holds at the solution.
        for s in [rock, snow] {
            approx::assert_relative_eq!(s.shear_rate * s.flow_depth / 2.0, 40.0, max_relative = 1e-9);
        }
    }

    #[test]
    fn collisional_depth_scales_as_two_thirds_power_of_u_d() {
        // σz = ρ Sa⁻¹ (γ̇d)² with Sa⁻¹ = g1 g2/g5 fixed at fixed e ⇒ H ∝ (ū d)^{2/3}.
        let m = kinetic_theory();
        let h1 = avalanche(0.01, 10.0).state(&m).unwrap().flow_depth;
        let h2 = avalanche(0.01, 80.0).state(&m).unwrap().flow_depth;
        let h3 = avalanche(0.08, 10.0).state(&m).unwrap().flow_depth;
        approx::assert_relative_eq!(h2 / h1, 8f64.powf(2.0 / 3.0), max_relative = 1e-6);
        approx::assert_relative_eq!(h3, h2, max_relative = 1e-6);
    }

    #[test]
    fn bad_input_names_the_field() {
        let m = kinetic_theory();
        let err = Avalanche { mean_velocity: -1.0, ..avalanche(0.05, 40.0) }.state(&m).unwrap_err();
        assert!(err.to_string().contains("mean_velocity"), "{err}");
        let err = Avalanche { void_ratio: 0.5, ..avalanche(0.05, 40.0) }.state(&m).unwrap_err();
        assert!(err.to_string().contains("void_ratio"), "{err}");
    }
}
