//! The steady-state summary and the profiles: estimators over the steady window with their
//! standard errors.

use granflow_rheology::{inertial_number, inverse_savage_number};

use crate::measure::linear_fit;
use crate::steady::{BlockStats, Estimate, block_average, summary_struct};
use granflow_dem::error::DemError;

use super::*;

/// The steady-state values every summary carries, each with an `_err` twin (the plane-shear
/// cell's keys, so that campaigns and fits read both cells alike; docs/ring-shear.md).
pub const SUMMARY_KEYS: [&str; 12] = [
    "void_ratio",
    "sigma_z",
    "tau_xz",
    "tau_xz_bottom",
    "mu",
    "shear_rate",
    "shear_velocity",
    "inertial_number",
    "inverse_savage",
    "granular_temperature",
    "coordination_number",
    "sliding_fraction",
];

/// Shear stress from the torque on a plate, τ = 3 T_z / (2π (R_o³ − R_i³)) (thesis Eq. 3.9):
/// the torque of a uniform τ over the annulus, ∫ τ r dA = τ 2π (R_o³ − R_i³)/3. Pa.
pub fn torque_to_shear_stress(torque: f64, inner_radius: f64, outer_radius: f64) -> f64 {
    3.0 * torque / (2.0 * std::f64::consts::PI * (outer_radius.powi(3) - inner_radius.powi(3)))
}

summary_struct! {
/// Steady-state results (summary.json). Every averaged quantity is an [`Estimate`] (value and
/// standard error), written to JSON as the two keys `x` and `x_err`.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary / SummaryJson {
    /// Void ratio e = A_h H_d / V_s − 1 (Sec. 3.3.3; module documentation).
    void_ratio with void_ratio_err,
    /// σ_Z^m on the top plate (Eq. 3.7), Pa.
    sigma_z with sigma_z_err,
    /// τ from the top plate's torque (Eq. 3.9), Pa.
    tau_xz with tau_xz_err,
    /// τ from the bottom plate's torque (Eq. 3.9), Pa: a check of `tau_xz`.
    tau_xz_bottom with tau_xz_bottom_err,
    /// μ = τ/σz.
    mu with mu_err,
    /// γ̇ = ω_z R / H_d (Eq. 3.10), 1/s.
    shear_rate with shear_rate_err,
    /// γ̇d, m/s.
    shear_velocity with shear_velocity_err,
    /// I = γ̇d √(ρ/σz).
    inertial_number with inertial_number_err,
    /// Sa⁻¹ = σz/(ρ d² γ̇²) (Eq. 3.8).
    inverse_savage with inverse_savage_err,
    /// Granular temperature of the central layers, m²/s².
    granular_temperature with granular_temperature_err,
    /// Coordination number of the central layers.
    coordination_number with coordination_number_err,
    /// Sliding fraction of the central layers.
    sliding_fraction with sliding_fraction_err,
    /// R times the slope −s dΩ/dz of the central layers' angular velocity, 1/s.
    shear_rate_profile with shear_rate_profile_err,
    /// H_s, m.
    height with height_err,
    /// H_d = H_s − d, m.
    effective_height with effective_height_err,
    /// σz on the bottom plate, Pa.
    sigma_z_bottom with sigma_z_bottom_err,
    /// σ_zz of the region d_max away from the plates (contact + kinetic), Pa.
    sigma_z_region with sigma_z_region_err,
    /// Solid fraction of that region.
    solid_fraction_region with solid_fraction_region_err,
    /// Torque on the top plate, s T_z, N m.
    torque_top with torque_top_err,
    /// Torque on the bottom plate, −s T_z, N m.
    torque_bottom with torque_bottom_err,
    /// Mean angular velocity of the flowing spheres, s L_z / Σ m r², rad/s.
    flow_angular_velocity with flow_angular_velocity_err,
    /// The applied σ_Z^a, Pa.
    sigma_z_applied: f64,
    /// σz / σ_Z^a − 1: how well the servo holds the stress.
    sigma_z_deviation: f64,
    /// τ_bottom / τ_top − 1.
    torque_mismatch: f64,
    /// Start of the averaging window, s since the start of the ramp.
    steady_state_time: f64,
    /// Total simulated time (all phases), s.
    simulated_time: f64,
    /// Whether the drift test found a steady state (false: the last half was averaged).
    steady_state_found: bool,
    /// Whether every block average reached its plateau (Lee et al. 2011).
    errors_converged: bool,
    /// The quantities whose blocking did not reach a plateau.
    unconverged_errors: Vec<String>,
    /// Length of the averaging window, s.
    averaging_time: f64,
    /// Time since the start of the ramp, s.
    shearing_time: f64,
    /// Records averaged.
    records_averaged: usize,
    /// Inner radius R_i, m.
    inner_radius: f64,
    /// Outer radius R_o, m.
    outer_radius: f64,
    /// Mean radius R, m.
    mean_radius: f64,
    /// Horizontal area A_h, m².
    area: f64,
    /// V_s of the void ratio (flowing spheres + one plate), m³.
    solids_volume: f64,
    /// Spheres of one plate.
    plate_spheres: usize,
    /// Nominal diameter d, m.
    diameter: f64,
    /// Particle density ρ, kg/m³.
    density: f64,
    /// ω_z, rad/s.
    angular_velocity: f64,
    /// Time step, s.
    time_step: f64,
    /// Engine steps.
    steps: u64,
    /// Flowing particles (single spheres and clumps).
    particles: usize,
    /// Of them, rigid clumps (`[clumps]`).
    clumps: usize,
    /// Layers of the vertical profile.
    layers: usize,
    /// Radial bins of the radial profile.
    radial_bins: usize,
}
}

/// One layer of the vertical profile (the grid summed over r).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct VerticalProfile {
    /// Height of the layer centre, m.
    pub z: f64,
    /// Solid fraction Σ V / (N_t A_h d_max) (Eq. 3.11).
    pub solid_fraction: f64,
    /// Least-squares angular velocity Ω, rad/s.
    pub angular_velocity: f64,
    /// Ω R, the azimuthal velocity at the mean radius, m/s.
    pub velocity_at_mean_radius: f64,
    /// Mass-weighted mean azimuthal velocity ū_θ, m/s.
    pub mean_azimuthal_velocity: f64,
    /// Granular temperature, m²/s².
    pub granular_temperature: f64,
    /// Coordination number.
    pub coordination_number: f64,
    /// Sliding fraction.
    pub sliding_fraction: f64,
}

/// One radial bin of the radial profile (the central layers).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct RadialProfile {
    /// Bin centre, m.
    pub r: f64,
    /// Inner edge, m.
    pub r_inner: f64,
    /// Outer edge, m.
    pub r_outer: f64,
    /// Solid fraction of the bin (sphere centres in the bin, z portions in the central layers).
    pub solid_fraction: f64,
    /// Mass-weighted mean azimuthal velocity, m/s.
    pub mean_azimuthal_velocity: f64,
    /// Least-squares angular velocity, rad/s.
    pub angular_velocity: f64,
    /// Granular temperature, m²/s² (each r × z cell's fluctuations about its own Ω, summed
    /// over the central layers).
    pub granular_temperature: f64,
    /// Coordination number.
    pub coordination_number: f64,
    /// Sliding fraction.
    pub sliding_fraction: f64,
    /// Local shear rate −s r̄ dΩ/dz over the central layers (r̄ the bin's rms radius), 1/s.
    pub shear_rate: f64,
    /// ω_z r̄ / H_d (Eq. 3.10 at the bin's radius), 1/s.
    pub shear_rate_eq_3_10: f64,
}

impl RingShearCell {
    /// Index range of the central layers.
    pub fn central_layers(&self) -> std::ops::Range<usize> {
        let ex = self.state.config.measure.exclude_layers;
        let n = self.state.grid.map_or(0, |g| g.layers);
        ex.min(n)..n.saturating_sub(ex)
    }

    /// Layer sums of the averaging window.
    fn window_layers(&self) -> Vec<RingBin> {
        let n = self.state.grid.map_or(0, |g| g.layers);
        let mut sums = vec![RingBin::default(); n];
        for r in self.window() {
            for (s, x) in sums.iter_mut().zip(&r.layers) {
                s.add(x);
            }
        }
        sums
    }

    /// The r × z grid over the averaging window: the blocks that start inside it (or the last
    /// block when none does).
    pub fn window_grid(&self) -> Vec<RingBin> {
        let Some(grid) = self.state.grid else { return Vec::new() };
        let start = self.window_start();
        let mut out = vec![RingBin::default(); grid.cells()];
        let mut any = false;
        for b in self.state.blocks.iter().filter(|b| b.first_record >= start) {
            any = true;
            for (s, x) in out.iter_mut().zip(&b.grid) {
                s.add(x);
            }
        }
        if !any && let Some(b) = self.state.blocks.last() {
            for (s, x) in out.iter_mut().zip(&b.grid) {
                s.add(x);
            }
        }
        out
    }

    /// The vertical profile over the averaging window.
    pub fn vertical_profile(&self) -> Vec<VerticalProfile> {
        let Some(grid) = self.state.grid else { return Vec::new() };
        let g = self.state.geometry;
        self.window_layers()
            .iter()
            .enumerate()
            .map(|(l, s)| {
                let omega = s.angular_velocity();
                VerticalProfile {
                    z: grid.layer_center(l),
                    solid_fraction: s.volume / (s.samples.max(1) as f64 * g.area * grid.thickness),
                    angular_velocity: omega,
                    velocity_at_mean_radius: omega * g.mean_radius,
                    mean_azimuthal_velocity: s.mu / s.mass,
                    granular_temperature: s.granular_temperature(),
                    coordination_number: s.coordination_number(),
                    sliding_fraction: s.sliding_fraction(),
                }
            })
            .collect()
    }

    /// The radial profile over the averaging window (central layers).
    pub fn radial_profile(&self) -> Vec<RadialProfile> {
        let Some(grid) = self.state.grid else { return Vec::new() };
        let g = self.state.geometry;
        let cells = self.window_grid();
        let central = self.central_layers();
        let zc: Vec<f64> = central.clone().map(|l| grid.layer_center(l)).collect();
        let hd = self.window_mean(|o| o.effective_height);
        let omega = self.state.config.shear.angular_velocity;
        let nb = grid.radial_bins;
        (0..nb)
            .map(|b| {
                let mut s = RingBin::default();
                let mut om = Vec::with_capacity(zc.len());
                // Fluctuations about each cell's own Ω: the mean shear across the layers is
                // not temperature.
                let mut fluct = 0.0;
                for l in central.clone() {
                    let c = &cells[l * nb + b];
                    s.add(c);
                    om.push(c.angular_velocity());
                    fluct += c.azimuthal_fluctuation(c.angular_velocity()) + c.mvr2 + c.mvz2;
                }
                s.samples = cells.get(central.start * nb + b).map_or(0, |c| c.samples);
                let (lo, hi) = grid.bin_edges(b);
                let rbar = (s.mr2 / s.mass).sqrt();
                let vol = std::f64::consts::PI * (hi * hi - lo * lo) * grid.thickness * zc.len() as f64;
                let slope = if om.iter().all(|x| x.is_finite()) { linear_fit(&zc, &om).0 } else { f64::NAN };
                RadialProfile {
                    r: 0.5 * (lo + hi),
                    r_inner: lo,
                    r_outer: hi,
                    solid_fraction: s.volume / (s.samples.max(1) as f64 * vol),
                    mean_azimuthal_velocity: s.mu / s.mass,
                    angular_velocity: s.angular_velocity(),
                    granular_temperature: fluct / (3.0 * s.mass),
                    coordination_number: s.coordination_number(),
                    sliding_fraction: s.sliding_fraction(),
                    shear_rate: -g.sign * rbar * slope,
                    shear_rate_eq_3_10: omega.abs() * rbar / hd,
                }
            })
            .collect()
    }

    /// Bin centres (r, z) of the r × z grid, radial index fastest (as [`Self::window_grid`]).
    pub fn grid_centres(&self) -> Vec<(f64, f64)> {
        let Some(grid) = self.state.grid else { return Vec::new() };
        (0..grid.layers)
            .flat_map(|l| {
                (0..grid.radial_bins).map(move |b| {
                    let (lo, hi) = grid.bin_edges(b);
                    (0.5 * (lo + hi), grid.layer_center(l))
                })
            })
            .collect()
    }

    /// Solid fraction of each bin of [`Self::window_grid`] (radial bin by sphere centre, z
    /// portions exact).
    pub fn grid_solid_fraction(&self, cells: &[RingBin]) -> Vec<f64> {
        let Some(grid) = self.state.grid else { return Vec::new() };
        cells
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let (lo, hi) = grid.bin_edges(i % grid.radial_bins);
                let vol = std::f64::consts::PI * (hi * hi - lo * lo) * grid.thickness;
                c.volume / (c.samples.max(1) as f64 * vol)
            })
            .collect()
    }

    fn window_mean(&self, f: fn(&Observables) -> f64) -> f64 {
        let w = self.window();
        w.iter().map(|r| f(&r.obs)).sum::<f64>() / w.len() as f64
    }

    /// The steady-state results (module documentation). Errors when no full-velocity record
    /// exists yet.
    pub fn summary(&self) -> Result<Summary, DemError> {
        let win = self.window();
        let grid = self.state.grid.ok_or_else(|| DemError::InvalidSetup("no shearing records yet".into()))?;
        if win.len() < 2 {
            return Err(DemError::InvalidSetup(format!(
                "{} record(s) at the full angular velocity: too few to average",
                win.len()
            )));
        }
        let g = self.state.geometry;
        let cfg = &self.state.config;
        let central = self.central_layers();
        let zc: Vec<f64> = central.clone().map(|l| grid.layer_center(l)).collect();
        let mut unconverged: Vec<&'static str> = Vec::new();
        let mut named = |name: &'static str, x: &[f64]| -> BlockStats {
            let b = block_average(x);
            if !b.converged {
                unconverged.push(name);
            }
            b
        };
        let col = |f: fn(&Observables) -> f64| -> Vec<f64> { win.iter().map(|r| f(&r.obs)).collect() };
        // Profile estimators: window sums, then record by record with the window's layer Ω.
        let sums = self.window_layers();
        let omegas: Vec<f64> = central.clone().map(|l| sums[l].angular_velocity()).collect();
        let (slope, _) = linear_fit(&zc, &omegas);
        let rate_profile = -g.sign * g.mean_radius * slope;
        let central_stats = |layers: &[RingBin], om: &[f64]| -> (f64, f64, f64) {
            let (mut m, mut fl, mut spheres, mut ends, mut sliding) = (0.0, 0.0, 0u64, 0u64, 0u64);
            for (s, &o) in layers.iter().zip(om) {
                m += s.mass;
                fl += s.azimuthal_fluctuation(o) + s.mvr2 + s.mvz2;
                spheres += s.spheres;
                ends += s.contact_ends;
                sliding += s.sliding_ends;
            }
            let sf = if ends == 0 { 0.0 } else { sliding as f64 / ends as f64 };
            (fl / (3.0 * m), ends as f64 / spheres as f64, sf)
        };
        let (temperature, cn, sf) = central_stats(&sums[central.clone()], &omegas);
        let (mut rate_r, mut temp_r, mut cn_r, mut sf_r) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for r in win {
            let om: Vec<f64> = central.clone().map(|l| r.layers[l].angular_velocity()).collect();
            rate_r.push(-g.sign * g.mean_radius * linear_fit(&zc, &om).0);
            let (t, c, s) = central_stats(&r.layers[central.clone()], &omegas);
            temp_r.push(t);
            cn_r.push(c);
            sf_r.push(s);
        }
        let rate_p = named("shear_rate_profile", &rate_r);
        let temp = named("granular_temperature", &temp_r);
        let cn_s = named("coordination_number", &cn_r);
        let sf_s = named("sliding_fraction", &sf_r);
        let sz = named("sigma_z", &col(|o| o.sigma_z));
        let tau = named("tau_xz", &col(|o| o.tau_xz));
        let taub = named("tau_xz_bottom", &col(|o| o.tau_xz_bottom));
        let e = named("void_ratio", &col(|o| o.void_ratio));
        let hs = named("height", &col(|o| o.height));
        let hd = named("effective_height", &col(|o| o.effective_height));
        let szb = named("sigma_z_bottom", &col(|o| o.sigma_z_bottom));
        let szr = named("sigma_z_region", &col(|o| o.sigma_z_region));
        let vsr = named("solid_fraction_region", &col(|o| o.solid_fraction_region));
        let tt = named("torque_top", &col(|o| o.torque_top));
        let tb = named("torque_bottom", &col(|o| o.torque_bottom));
        let fav = named("flow_angular_velocity", &col(|o| o.flow_angular_velocity));
        let rho = cfg.material.density;
        let omega = cfg.shear.angular_velocity;
        // Eq. 3.10 at the window's mean H_d.
        let rate = omega.abs() * g.mean_radius / hd.mean;
        let sv = rate * g.d;
        let mu = tau.mean / sz.mean;
        let inertial = inertial_number(sv, rho, sz.mean);
        let inv_sa = inverse_savage_number(sv, rho, sz.mean);
        // Delta method record by record: relative changes of τ, σz and γ̇ (dγ̇/γ̇ = −dH_d/H_d).
        let lin = |f: &dyn Fn(f64, f64, f64) -> f64| -> Vec<f64> {
            win.iter()
                .map(|r| {
                    f(
                        (r.obs.tau_xz - tau.mean) / tau.mean,
                        (r.obs.sigma_z - sz.mean) / sz.mean,
                        -(r.obs.effective_height - hd.mean) / hd.mean,
                    )
                })
                .collect()
        };
        let rate_s = named("shear_rate", &lin(&|_, _, dg| rate * dg));
        let mu_s = named("mu", &lin(&|dt, ds, _| mu * (dt - ds)));
        let i_s = named("inertial_number", &lin(&|_, ds, dg| inertial * (dg - 0.5 * ds)));
        let sa_s = named("inverse_savage", &lin(&|_, ds, dg| inv_sa * (ds - 2.0 * dg)));
        let rec_time = self.sim.time_step() * self.record_steps() as f64;
        let ramp_time = self.ramp_total() as f64 * self.sim.time_step();
        let summary = Summary {
            void_ratio: e.into(),
            sigma_z: sz.into(),
            tau_xz: tau.into(),
            tau_xz_bottom: taub.into(),
            mu: Estimate::new(mu, mu_s.std_err),
            shear_rate: Estimate::new(rate, rate_s.std_err),
            shear_velocity: Estimate::new(sv, rate_s.std_err * g.d),
            inertial_number: Estimate::new(inertial, i_s.std_err),
            inverse_savage: Estimate::new(inv_sa, sa_s.std_err),
            granular_temperature: Estimate::new(temperature, temp.std_err),
            coordination_number: Estimate::new(cn, cn_s.std_err),
            sliding_fraction: Estimate::new(sf, sf_s.std_err),
            shear_rate_profile: Estimate::new(rate_profile, rate_p.std_err),
            height: hs.into(),
            effective_height: hd.into(),
            sigma_z_bottom: szb.into(),
            sigma_z_region: szr.into(),
            solid_fraction_region: vsr.into(),
            torque_top: tt.into(),
            torque_bottom: tb.into(),
            flow_angular_velocity: fav.into(),
            sigma_z_applied: cfg.control.sigma_z,
            sigma_z_deviation: sz.mean / cfg.control.sigma_z - 1.0,
            torque_mismatch: taub.mean / tau.mean - 1.0,
            steady_state_time: ramp_time + self.window_start() as f64 * rec_time,
            simulated_time: self.sim.time(),
            steady_state_found: self.state.steady_found,
            errors_converged: unconverged.is_empty(),
            unconverged_errors: unconverged.iter().map(|s| s.to_string()).collect(),
            averaging_time: win.len() as f64 * rec_time,
            shearing_time: self.shear_time(),
            records_averaged: win.len(),
            inner_radius: g.inner_radius,
            outer_radius: g.outer_radius,
            mean_radius: g.mean_radius,
            area: g.area,
            solids_volume: g.solids_volume,
            plate_spheres: g.plate_spheres,
            diameter: g.d,
            density: rho,
            angular_velocity: omega,
            time_step: self.sim.time_step(),
            steps: self.sim.step_count(),
            particles: self.state.flow_ids.len() + self.state.clumps.len(),
            clumps: self.state.clumps.len(),
            layers: grid.layers,
            radial_bins: grid.radial_bins,
        };
        if let Some(name) = summary.first_non_finite() {
            return Err(DemError::InvalidSetup(format!(
                "summary: {name} is not finite over the steady window (an empty central region? the plates \
                 are {:.3e} m apart)",
                hd.mean
            )));
        }
        Ok(summary)
    }
}
