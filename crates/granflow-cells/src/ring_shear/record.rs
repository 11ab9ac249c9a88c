//! Sampling: the observables of one sample (plate loads, heights, region stress), the r × z
//! grid of the profiles, and their accumulation into records and blocks.

use serde::{Deserialize, Serialize};

use crate::measure::{Slab, measure_slab, sphere_slab_volume};

use super::*;

/// Sums of one bin of the r × z grid over its spheres and samples; m is the mass portion
/// m V^L / V of a sphere in the bin's layer (Eq. 3.11), the sphere counting in the radial bin of
/// its centre. Cylindrical components: u_θ = (x u_y − y u_x)/r, u_r = (x u_x + y u_y)/r.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RingBin {
    /// Σ V^L, m³.
    pub volume: f64,
    /// Σ m, kg.
    pub mass: f64,
    /// Σ m r², kg m².
    pub mr2: f64,
    /// Σ m u_θ, kg m/s.
    pub mu: f64,
    /// Σ m u_θ r, kg m²/s.
    pub mur: f64,
    /// Σ m u_θ², kg m²/s².
    pub mu2: f64,
    /// Σ m u_r², kg m²/s².
    pub mvr2: f64,
    /// Σ m u_z², kg m²/s².
    pub mvz2: f64,
    /// Spheres with their centre in the bin, summed over samples.
    pub spheres: u64,
    /// Contact ends at those spheres.
    pub contact_ends: u64,
    /// Of those, sliding.
    pub sliding_ends: u64,
    /// Samples accumulated (N_t of Eq. 3.11).
    pub samples: u64,
}

impl RingBin {
    /// Adds another accumulation (samples included).
    pub fn add(&mut self, o: &RingBin) {
        self.volume += o.volume;
        self.mass += o.mass;
        self.mr2 += o.mr2;
        self.mu += o.mu;
        self.mur += o.mur;
        self.mu2 += o.mu2;
        self.mvr2 += o.mvr2;
        self.mvz2 += o.mvz2;
        self.spheres += o.spheres;
        self.contact_ends += o.contact_ends;
        self.sliding_ends += o.sliding_ends;
        self.samples += o.samples;
    }

    /// Least-squares angular velocity Ω = Σ m u_θ r / Σ m r² (minimises Σ m (u_θ − Ω r)²), rad/s.
    pub fn angular_velocity(&self) -> f64 {
        self.mur / self.mr2
    }

    /// Σ m (u_θ − Ω r)² for a given Ω, kg m²/s².
    pub fn azimuthal_fluctuation(&self, omega: f64) -> f64 {
        (self.mu2 - 2.0 * omega * self.mur + omega * omega * self.mr2).max(0.0)
    }

    /// Granular temperature T = (⟨(u_θ − Ω r)²⟩ + ⟨u_r²⟩ + ⟨u_z²⟩)/3 with the bin's own Ω
    /// (Eq. 3.6e–g in cylindrical components), m²/s².
    pub fn granular_temperature(&self) -> f64 {
        (self.azimuthal_fluctuation(self.angular_velocity()) + self.mvr2 + self.mvz2) / (3.0 * self.mass)
    }

    /// Coordination number: contact ends per sphere centre in the bin.
    pub fn coordination_number(&self) -> f64 {
        self.contact_ends as f64 / self.spheres as f64
    }

    /// Sliding fraction: sliding contact ends / contact ends (0 without contacts).
    pub fn sliding_fraction(&self) -> f64 {
        if self.contact_ends == 0 { 0.0 } else { self.sliding_ends as f64 / self.contact_ends as f64 }
    }
}

/// The r × z grid of the profiles.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct Grid {
    pub(crate) inner_radius: f64,
    pub(crate) outer_radius: f64,
    pub(crate) radial_bins: usize,
    /// Bottom of layer 0 (the top of the bottom plate, z = d), m.
    pub(crate) base: f64,
    /// Layer thickness d_max, m.
    pub(crate) thickness: f64,
    pub(crate) layers: usize,
}

impl Grid {
    pub(crate) fn cells(&self) -> usize {
        self.radial_bins * self.layers
    }

    pub(crate) fn bin_width(&self) -> f64 {
        (self.outer_radius - self.inner_radius) / self.radial_bins as f64
    }

    /// Radial bin of radius r (clamped into the grid).
    pub(crate) fn bin_of(&self, r: f64) -> usize {
        let b = ((r - self.inner_radius) / self.bin_width()).floor();
        if b.is_nan() || b < 0.0 { 0 } else { (b as usize).min(self.radial_bins - 1) }
    }

    /// Height of the centre of layer `l`, m.
    pub(crate) fn layer_center(&self, l: usize) -> f64 {
        self.base + (l as f64 + 0.5) * self.thickness
    }

    /// Inner and outer radius of bin `b`, m.
    pub(crate) fn bin_edges(&self, b: usize) -> (f64, f64) {
        let w = self.bin_width();
        (self.inner_radius + b as f64 * w, self.inner_radius + (b + 1) as f64 * w)
    }

    /// Adds one sample of the free spheres (and their contacts) to `grid` (length
    /// [`Grid::cells`]).
    pub(crate) fn accumulate(&self, sim: &Simulation, grid: &mut [RingBin]) {
        let p = &sim.particles;
        let top = self.base + self.layers as f64 * self.thickness;
        let nb = self.radial_bins;
        // The cell of each sphere's centre (for the contact counts), usize::MAX outside.
        let mut home = vec![usize::MAX; p.len()];
        for (k, h) in home.iter_mut().enumerate() {
            if !sim.is_free(k) {
                continue;
            }
            let x = p.position[k];
            let (z, rad) = (x[2], p.radius[k]);
            if z + rad <= self.base || z - rad >= top {
                continue;
            }
            let r = (x[0] * x[0] + x[1] * x[1]).sqrt();
            let b = self.bin_of(r);
            let u = p.velocity[k];
            let (ut, ur) = if r > 0.0 {
                ((x[0] * u[1] - x[1] * u[0]) / r, (x[0] * u[0] + x[1] * u[1]) / r)
            } else {
                (0.0, (u[0] * u[0] + u[1] * u[1]).sqrt())
            };
            if z >= self.base && z < top {
                let l = (((z - self.base) / self.thickness).floor() as usize).min(self.layers - 1);
                *h = l * nb + b;
                grid[*h].spheres += 1;
            }
            let first = (((z - rad - self.base) / self.thickness).floor().max(0.0)) as usize;
            let last = ((((z + rad - self.base) / self.thickness).floor()) as usize).min(self.layers - 1);
            let vsph = 4.0 / 3.0 * std::f64::consts::PI * rad * rad * rad;
            // A clump member's sphere counts with its share of the clump's volume.
            let share = sim.volume_share(k);
            for l in first..=last {
                let lo = self.base + l as f64 * self.thickness;
                let v = sphere_slab_volume(z, rad, lo, lo + self.thickness);
                if v <= 0.0 {
                    continue;
                }
                let m = p.mass[k] * v / vsph;
                let s = &mut grid[l * nb + b];
                s.volume += v * share;
                s.mass += m;
                s.mr2 += m * r * r;
                s.mu += m * ut;
                s.mur += m * ut * r;
                s.mu2 += m * ut * ut;
                s.mvr2 += m * ur * ur;
                s.mvz2 += m * u[2] * u[2];
            }
        }
        for c in sim.contacts() {
            for k in [c.index_a, c.index_b] {
                if home[k] != usize::MAX {
                    grid[home[k]].contact_ends += 1;
                    if c.sliding {
                        grid[home[k]].sliding_ends += 1;
                    }
                }
            }
        }
        for s in grid.iter_mut() {
            s.samples += 1;
        }
    }

    /// The grid summed over r: one bin per layer.
    pub(crate) fn layer_sums(&self, grid: &[RingBin]) -> Vec<RingBin> {
        let nb = self.radial_bins;
        (0..self.layers)
            .map(|l| {
                let mut s = RingBin::default();
                for b in &grid[l * nb..(l + 1) * nb] {
                    s.add(b);
                }
                s.samples = grid[l * nb].samples;
                s
            })
            .collect()
    }
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub(crate) struct Accumulator {
    pub(crate) samples: u64,
    pub(crate) obs: Observables,
    pub(crate) grid: Vec<RingBin>,
}

impl RingShearCell {
    /// Takes one sample (`omega`: the bottom plate's angular velocity in this step).
    pub(crate) fn take_sample(&mut self, omega: f64) -> Result<(), DemError> {
        let g = self.state.geometry;
        let cfg = &self.state.config;
        let zt = self.top_z();
        let r = 0.5 * g.d;
        let height = zt + r;
        let hd = height - g.d;
        let slab = Slab { lo: g.d + g.dmax, hi: zt - r - g.dmax, area: g.area };
        let ms = if slab.hi > slab.lo { Some(measure_slab(&self.sim, &slab)) } else { None };
        let top = self.sim.group_load(self.state.top);
        let bottom = self.sim.group_load(self.state.bottom);
        let s = g.sign;
        let p = &self.sim.particles;
        let (mut ke, mut lz, mut i_z) = (0.0, 0.0, 0.0);
        for k in 0..p.len() {
            if self.sim.is_free(k) {
                let (x, u, m) = (p.position[k], p.velocity[k], p.mass[k]);
                ke += 0.5 * m * (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
                lz += m * (x[0] * u[1] - x[1] * u[0]);
                i_z += m * (x[0] * x[0] + x[1] * x[1]);
            }
        }
        let tt = s * top.torque[2];
        let tb = -s * bottom.torque[2];
        let obs = Observables {
            height,
            effective_height: hd,
            void_ratio: g.area * hd / g.solids_volume - 1.0,
            sigma_z: top.force[2] / g.area,
            sigma_z_bottom: -bottom.force[2] / g.area,
            sigma_z_region: ms.map_or(f64::NAN, |m| m.stress()[2][2]),
            solid_fraction_region: ms.map_or(f64::NAN, |m| m.solid_fraction),
            torque_top: tt,
            torque_bottom: tb,
            tau_xz: torque_to_shear_stress(tt, g.inner_radius, g.outer_radius),
            tau_xz_bottom: torque_to_shear_stress(tb, g.inner_radius, g.outer_radius),
            shear_rate: omega.abs() * g.mean_radius / hd,
            flow_angular_velocity: s * lz / i_z,
            kinetic_energy: ke,
            plate_velocity: self.state.servo.velocity,
            coordination_number: ms.map_or(f64::NAN, |m| m.coordination_number()),
            sliding_fraction: ms.map_or(f64::NAN, |m| m.sliding_fraction()),
        };
        let shear_time = self.shear_time();
        let record_samples = cfg.measure.record_samples;
        let acc = &mut self.state.acc;
        acc.obs.add_scaled(&obs, 1.0);
        acc.samples += 1;
        if self.state.phase == Phase::Shearing
            && let Some(grid) = &self.state.grid
        {
            if acc.grid.len() != grid.cells() {
                acc.grid = vec![RingBin::default(); grid.cells()];
            }
            grid.accumulate(&self.sim, &mut acc.grid);
        }
        if acc.samples == record_samples {
            let mut mean = Observables::default();
            mean.add_scaled(&acc.obs, 1.0 / acc.samples as f64);
            let cells = std::mem::take(&mut acc.grid);
            self.state.acc = Accumulator::default();
            let layers = match (&self.state.grid, cells.is_empty()) {
                (Some(grid), false) => grid.layer_sums(&cells),
                _ => Vec::new(),
            };
            let rec = Record {
                time: self.sim.time(),
                shear_time,
                phase: self.state.phase,
                angular_velocity: omega,
                obs: mean,
                layers,
            };
            self.state.records.push(rec);
            if self.state.phase == Phase::Shearing {
                let index = self.state.records.len() - 1 - self.state.first_shear_record;
                let start_new = self.state.blocks.last().is_none_or(|b| b.records >= GRID_BLOCK_RECORDS);
                if start_new {
                    self.state.blocks.push(GridBlock {
                        first_record: index,
                        records: 0,
                        grid: vec![RingBin::default(); cells.len()],
                    });
                }
                if let Some(b) = self.state.blocks.last_mut() {
                    for (s, x) in b.grid.iter_mut().zip(&cells) {
                        s.add(x);
                    }
                    b.records += 1;
                }
                self.check_finished();
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use granflow_dem::{Domain, Material, ParticleSpec, SimConfig};

    /// Eq. 3.10 against an analytic linear profile: spheres (small against a layer) at the layer
    /// centres of an annulus move with u_θ = Ω(z) r, Ω falling linearly from ω at the bottom
    /// plate's centres (z = d/2) to 0 at the top plate's (z = d/2 + H_d). The grid's layer Ω
    /// and the profile slope then give R ω/H_d — Eq. 3.10 — and the local rate r̄ ω/H_d.
    #[test]
    fn a_linear_profile_gives_eq_3_10() {
        let (d, ri, ro, omega) = (0.005, 0.02, 0.04, 30.0);
        let grid = Grid {
            inner_radius: ri,
            outer_radius: ro,
            radial_bins: 4,
            base: d,
            thickness: 0.0055,
            layers: 6,
        };
        let hd = d + 6.0 * grid.thickness; // top plate centres at z = d/2 + H_d, just above the grid
        let z0 = 0.5 * d;
        let domain = Domain { lo: [-0.05, -0.05, 0.0], hi: [0.05, 0.05, 0.05], periodic: [false; 3] };
        let mut sim = Simulation::new(SimConfig::new(domain, Material::thesis_table_3_1(), d)).unwrap();
        for l in 0..grid.layers {
            let z = grid.layer_center(l);
            let w = omega * (1.0 - (z - z0) / hd);
            for b in 0..grid.radial_bins {
                let (lo, hi) = grid.bin_edges(b);
                let r = 0.5 * (lo + hi);
                for k in 0..12 {
                    let t = k as f64 * std::f64::consts::PI / 6.0 + 0.1 * b as f64;
                    let mut s = ParticleSpec::new([r * t.cos(), r * t.sin(), z], 1e-4);
                    s.velocity = [-w * r * t.sin(), w * r * t.cos(), 0.0];
                    sim.add_particle(s).unwrap();
                }
            }
        }
        let mut cells = vec![RingBin::default(); grid.cells()];
        grid.accumulate(&sim, &mut cells);
        let layers = grid.layer_sums(&cells);
        let zc: Vec<f64> = (0..grid.layers).map(|l| grid.layer_center(l)).collect();
        let om: Vec<f64> = layers.iter().map(|s| s.angular_velocity()).collect();
        let r_mean = 0.5 * (ri + ro);
        let profile_rate = -r_mean * crate::measure::linear_fit(&zc, &om).0;
        let eq_3_10 = omega * r_mean / hd;
        assert!((profile_rate / eq_3_10 - 1.0).abs() < 1e-12, "{profile_rate} vs {eq_3_10}");
        // No fluctuation about the rigid rotation of each layer.
        for s in &layers {
            // Round-off of Σ m u² − 2Ω Σ m u r + Ω² Σ m r² with u² ≈ (ω R_o)² ≈ 1.4 m²/s².
            assert!(s.granular_temperature() < 1e-14, "{}", s.granular_temperature());
            assert_eq!(s.samples, 1);
        }
        // Every bin of the grid holds its 12 spheres, and the volume is the spheres'.
        assert!(cells.iter().all(|c| c.spheres == 12));
        let v: f64 = cells.iter().map(|c| c.volume).sum();
        let expected = (grid.cells() * 12) as f64 * 4.0 / 3.0 * std::f64::consts::PI * 1e-12;
        assert!((v / expected - 1.0).abs() < 1e-12);
    }
}
