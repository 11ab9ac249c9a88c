//! The steady-state summary: estimators over the steady window with their standard errors.

use granflow_rheology::{inertial_number, inverse_savage_number};

use crate::measure::{LayerProfile, LayerSums, central_fluctuations, linear_fit};
use crate::steady::{BlockStats, Estimate, block_average, summary_struct};
use granflow_dem::error::DemError;

use super::*;

/// The steady-state values every summary carries, each with an `_err` twin: the keys of
/// `summary.json` (docs/plane-shear.md).
pub const SUMMARY_KEYS: [&str; 11] = [
    "void_ratio",
    "sigma_z",
    "tau_xz",
    "mu",
    "shear_rate",
    "shear_velocity",
    "inertial_number",
    "inverse_savage",
    "granular_temperature",
    "coordination_number",
    "sliding_fraction",
];

summary_struct! {
/// Steady-state results (summary.json). Every averaged quantity is an [`Estimate`] (value and
/// standard error), written to JSON as the two keys `x` and `x_err`; the other entries are
/// plain values.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary / SummaryJson {
    /// Void ratio of the measurement region (Sec. 3.2.3).
    void_ratio with void_ratio_err,
    /// σz of the region, contact + kinetic (Eq. 3.5), Pa.
    sigma_z with sigma_z_err,
    /// τxz of the region, Pa.
    tau_xz with tau_xz_err,
    /// μ = τxz/σz.
    mu with mu_err,
    /// γ̇ from the central layers, 1/s.
    shear_rate with shear_rate_err,
    /// γ̇d, m/s.
    shear_velocity with shear_velocity_err,
    /// I = γ̇d √(ρ/σz).
    inertial_number with inertial_number_err,
    /// Sa⁻¹ = σz/(ρ (γ̇d)²) (Eq. 3.8).
    inverse_savage with inverse_savage_err,
    /// T = (⟨u′²_x⟩ + ⟨u²_y⟩ + ⟨u²_z⟩)/3 (Eq. 3.6e–g), m²/s².
    granular_temperature with granular_temperature_err,
    /// Coordination number in the region.
    coordination_number with coordination_number_err,
    /// Sliding fraction in the region.
    sliding_fraction with sliding_fraction_err,
    /// Start of the averaging window, s since the start of shearing.
    steady_state_time: f64,
    /// Total simulated time (all phases), s.
    simulated_time: f64,
    /// Whether the drift test found a steady state (false: the last half was averaged).
    steady_state_found: bool,
    /// Whether every block average reached its plateau (Lee et al. 2011).
    errors_converged: bool,
    /// The quantities whose blocking did not reach a plateau (their `_err` is then a lower
    /// bound: average longer).
    unconverged_errors: Vec<String>,
    /// Length of the averaging window, s.
    averaging_time: f64,
    /// Time since the start of shearing, s.
    shearing_time: f64,
    /// Records averaged.
    records_averaged: usize,
    /// Cell void ratio (App. A.1 `Void_R`).
    void_ratio_cell with void_ratio_cell_err,
    /// Void ratio of App. A.1's measurement sphere (what the thesis's tables report).
    void_ratio_sphere with void_ratio_sphere_err,
    /// Mean x-velocity of the flowing spheres, m/s.
    flow_velocity with flow_velocity_err,
    /// Solid fraction of the region.
    solid_fraction with solid_fraction_err,
    /// The applied (prescribed) σz, Pa.
    sigma_z_applied: f64,
    /// σz on the top layer from the flowing spheres, Pa.
    sigma_z_wall with sigma_z_wall_err,
    /// σz on the bottom layer, Pa.
    sigma_z_bottom with sigma_z_bottom_err,
    /// σz the servo measured, Pa.
    sigma_z_servo with sigma_z_servo_err,
    /// Contact part of σz in the region, Pa.
    sigma_z_contact with sigma_z_contact_err,
    /// Kinetic part of σz in the region, Pa.
    sigma_z_kinetic with sigma_z_kinetic_err,
    /// τxz on the bottom layer, Pa.
    tau_xz_wall with tau_xz_wall_err,
    /// Shear rate from the region's velocity fit, 1/s.
    shear_rate_region with shear_rate_region_err,
    /// √⟨u′²_x⟩ of the central layers (Eq. 3.6e), m/s.
    fluctuation_velocity_x: f64,
    /// √⟨u²_y⟩ (Eq. 3.6f), m/s.
    fluctuation_velocity_y: f64,
    /// √⟨u²_z⟩ (Eq. 3.6g), m/s.
    fluctuation_velocity_z: f64,
    /// Nominal diameter d, m.
    diameter: f64,
    /// Particle density ρ, kg/m³.
    density: f64,
    /// Bottom velocity, m/s.
    bottom_velocity: f64,
    /// Time step, s.
    time_step: f64,
    /// Engine steps.
    steps: u64,
    /// Flowing spheres.
    particles: usize,
    /// Layers of the profile.
    layers: usize,
}
}

impl PlaneShearCell {
    /// Time-and-sphere averaged layer profiles over the averaging window (Eq. 3.6a–d, 3.11).
    pub fn profiles(&self) -> Vec<LayerProfile> {
        let Some(layers) = &self.state.layers else { return Vec::new() };
        let sums = window_sums(self.window(), layers.count);
        sums.iter().enumerate().map(|(l, s)| layers.profile(l, s)).collect()
    }

    /// Index range of the central layers.
    pub fn central_layers(&self) -> std::ops::Range<usize> {
        let ex = self.state.config.measure.exclude_layers;
        let n = self.state.layers.map_or(0, |l| l.count);
        ex.min(n)..n.saturating_sub(ex)
    }

    /// The steady-state results (module documentation). Errors when no full-velocity record
    /// exists yet.
    pub fn summary(&self) -> Result<Summary, DemError> {
        let win = self.window();
        let layers =
            self.state.layers.ok_or_else(|| DemError::InvalidSetup("no shearing records yet".into()))?;
        if win.len() < 2 {
            return Err(DemError::InvalidSetup(format!(
                "{} record(s) at the full velocity: too few to average",
                win.len()
            )));
        }
        let g = self.state.geometry;
        let cfg = &self.state.config;
        let central = self.central_layers();
        let zc: Vec<f64> = central.clone().map(|l| layers.center(l)).collect();
        let mut unconverged: Vec<&'static str> = Vec::new();
        let mut named = |name: &'static str, x: &[f64]| -> BlockStats {
            let b = block_average(x);
            if !b.converged {
                unconverged.push(name);
            }
            b
        };
        let col = |f: fn(&Observables) -> f64| -> Vec<f64> { win.iter().map(|r| f(&r.obs)).collect() };
        // Layer-based estimators: window sums, then record by record with the window's means.
        let sums = window_sums(win, layers.count);
        let means: Vec<f64> = central.clone().map(|l| sums[l].mux / sums[l].mass).collect();
        let (slope, _) = linear_fit(&zc, &means);
        let shear_rate = -g.sign * slope;
        let fl = central_fluctuations(&sums[central.clone()], &means);
        let temperature = (fl[0] + fl[1] + fl[2]) / 3.0;
        let mut rate_r = Vec::with_capacity(win.len());
        let mut temp_r = Vec::with_capacity(win.len());
        for r in win {
            let m: Vec<f64> = central.clone().map(|l| r.layers[l].mux / r.layers[l].mass).collect();
            rate_r.push(-g.sign * linear_fit(&zc, &m).0);
            let f = central_fluctuations(&r.layers[central.clone()], &means);
            temp_r.push((f[0] + f[1] + f[2]) / 3.0);
        }
        let rate = named("shear_rate", &rate_r);
        let temp = named("granular_temperature", &temp_r);
        let sz = named("sigma_z", &col(|o| o.sigma_z));
        let tau = named("tau_xz", &col(|o| o.tau_xz));
        let e = named("void_ratio", &col(|o| o.void_ratio));
        let ecell = named("void_ratio_cell", &col(|o| o.void_ratio_cell));
        let esph = named("void_ratio_sphere", &col(|o| o.void_ratio_sphere));
        let flow = named("flow_velocity", &col(|o| o.flow_velocity));
        let vs = named("solid_fraction", &col(|o| o.solid_fraction));
        let cn = named("coordination_number", &col(|o| o.coordination_number));
        let sf = named("sliding_fraction", &col(|o| o.sliding_fraction));
        let szw = named("sigma_z_wall", &col(|o| o.sigma_z_wall));
        let szb = named("sigma_z_bottom", &col(|o| o.sigma_z_bottom));
        let szs = named("sigma_z_servo", &col(|o| o.sigma_z_servo));
        let szc = named("sigma_z_contact", &col(|o| o.sigma_z_contact));
        let szk = named("sigma_z_kinetic", &col(|o| o.sigma_z_kinetic));
        let tw = named("tau_xz_wall", &col(|o| o.tau_xz_wall));
        let rr = named("shear_rate_region", &col(|o| o.shear_rate_region));
        let rho = cfg.material.density;
        let sv = shear_rate * g.d;
        let mu = tau.mean / sz.mean;
        let inertial = inertial_number(sv, rho, sz.mean);
        let inv_sa = inverse_savage_number(sv, rho, sz.mean);
        // Delta method record by record: relative changes of the inputs.
        let lin = |f: &dyn Fn(f64, f64, f64) -> f64| -> Vec<f64> {
            win.iter()
                .zip(&rate_r)
                .map(|(r, &gr)| {
                    f(
                        (r.obs.tau_xz - tau.mean) / tau.mean,
                        (r.obs.sigma_z - sz.mean) / sz.mean,
                        (gr - shear_rate) / shear_rate,
                    )
                })
                .collect()
        };
        let mu_s = named("mu", &lin(&|dt, ds, _| mu * (dt - ds)));
        let i_s = named("inertial_number", &lin(&|_, ds, dg| inertial * (dg - 0.5 * ds)));
        let sa_s = named("inverse_savage", &lin(&|_, ds, dg| inv_sa * (ds - 2.0 * dg)));
        let rec_time = self.sim.time_step() * self.record_steps() as f64;
        let start = self.shear_records().len() - win.len();
        let ramp_time = self.ramp_total() as f64 * self.sim.time_step();
        let summary = Summary {
            void_ratio: e.into(),
            sigma_z: sz.into(),
            tau_xz: tau.into(),
            mu: Estimate::new(mu, mu_s.std_err),
            shear_rate: Estimate::new(shear_rate, rate.std_err),
            shear_velocity: Estimate::new(sv, rate.std_err * g.d),
            inertial_number: Estimate::new(inertial, i_s.std_err),
            inverse_savage: Estimate::new(inv_sa, sa_s.std_err),
            granular_temperature: Estimate::new(temperature, temp.std_err),
            coordination_number: cn.into(),
            sliding_fraction: sf.into(),
            steady_state_time: ramp_time + start as f64 * rec_time,
            simulated_time: self.sim.time(),
            steady_state_found: self.state.steady_found,
            errors_converged: unconverged.is_empty(),
            unconverged_errors: unconverged.iter().map(|s| s.to_string()).collect(),
            averaging_time: win.len() as f64 * rec_time,
            shearing_time: self.shear_time(),
            records_averaged: win.len(),
            void_ratio_cell: ecell.into(),
            void_ratio_sphere: esph.into(),
            flow_velocity: flow.into(),
            solid_fraction: vs.into(),
            sigma_z_applied: cfg.control.sigma_z,
            sigma_z_wall: szw.into(),
            sigma_z_bottom: szb.into(),
            sigma_z_servo: szs.into(),
            sigma_z_contact: szc.into(),
            sigma_z_kinetic: szk.into(),
            tau_xz_wall: tw.into(),
            shear_rate_region: rr.into(),
            fluctuation_velocity_x: fl[0].sqrt(),
            fluctuation_velocity_y: fl[1].sqrt(),
            fluctuation_velocity_z: fl[2].sqrt(),
            diameter: g.d,
            density: rho,
            bottom_velocity: cfg.shear.bottom_velocity,
            time_step: self.sim.time_step(),
            steps: self.sim.step_count(),
            particles: self.state.flow_ids.len(),
            layers: layers.count,
        };
        if let Some(name) = summary.first_non_finite() {
            return Err(DemError::InvalidSetup(format!(
                "summary: {name} is not finite over the steady window (an empty measurement region? \
                 measure.region_margin = {} d_max leaves a region {:.3e} m thick)",
                cfg.measure.region_margin,
                self.region_thickness()
            )));
        }
        Ok(summary)
    }
}

/// Layer sums of a window of records, layer by layer.
pub(crate) fn window_sums(win: &[Record], count: usize) -> Vec<LayerSums> {
    let mut sums = vec![LayerSums::default(); count];
    for r in win {
        for (s, x) in sums.iter_mut().zip(&r.layers) {
            s.add(x);
        }
    }
    sums
}
