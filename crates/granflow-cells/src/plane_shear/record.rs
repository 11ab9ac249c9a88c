//! Sampling: the observables of one sample (region stress, wall stresses, void ratios, layer
//! sums) and their accumulation into records.

use serde::{Deserialize, Serialize};

use granflow_rheology::kinetic::void_ratio;

use crate::measure::{LayerSums, Slab, measure_slab, sphere_solid_fraction};

use super::*;

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub(crate) struct Accumulator {
    pub(crate) samples: u64,
    pub(crate) obs: Observables,
    pub(crate) layers: Vec<LayerSums>,
}

impl PlaneShearCell {
    /// The measurement region's current thickness, m.
    pub(crate) fn region_thickness(&self) -> f64 {
        let g = self.state.geometry;
        let m = &self.state.config.measure;
        let r = 0.5 * g.d;
        (self.top_z() - r - m.region_margin * g.dmax) - (g.d + m.region_margin * g.dmax)
    }

    /// Takes one sample. Errors (instead of recording NaN or infinite observables) when the
    /// measurement region or the measurement sphere holds no flowing sphere: the packing has
    /// become thinner than the two region margins.
    pub(crate) fn take_sample(&mut self, bottom_v: f64) -> Result<(), DemError> {
        let g = self.state.geometry;
        let m = &self.state.config.measure;
        let zl = self.top_z();
        let r = 0.5 * g.d;
        let h = zl + r;
        let slab =
            Slab { lo: g.d + m.region_margin * g.dmax, hi: zl - r - m.region_margin * g.dmax, area: g.area };
        let ms = measure_slab(&self.sim, &slab);
        let dom = self.sim.config().domain.lengths();
        let sphere_r = (0.5 * h - g.d).min(0.5 * dom[0].min(dom[1]));
        if !(slab.hi > slab.lo && ms.spheres > 0 && sphere_r > 0.0) {
            return Err(DemError::InvalidSetup(format!(
                "the measurement region is empty at t = {:.6e} s ({} phase): the top layer is at z = {zl:.6e} m, \
                 the region z ∈ [{:.6e}, {:.6e}] m holds {} flowing spheres; the packing is thinner than \
                 measure.region_margin = {} d_max at each boundary (raise cell.particles or lower \
                 measure.region_margin)",
                self.sim.time(),
                self.state.phase.name(),
                slab.lo,
                slab.hi,
                ms.spheres,
                m.region_margin
            )));
        }
        let st = ms.stress();
        let ft = self.sim.group_load(self.state.top).force;
        let fb = self.sim.group_load(self.state.bottom).force;
        let s = g.sign;
        let p = &self.sim.particles;
        let (mut ke, mut mass, mut mom) = (0.0, 0.0, 0.0);
        for k in 0..p.len() {
            if self.sim.is_free(k) {
                let u = p.velocity[k];
                ke += 0.5 * p.mass[k] * (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
                mass += p.mass[k];
                mom += p.mass[k] * u[0];
            }
        }
        let vs_sphere = sphere_solid_fraction(&self.sim, [0.5 * dom[0], 0.5 * dom[1], 0.5 * h], sphere_r);
        let obs = Observables {
            top_height: h,
            void_ratio_cell: void_ratio(g.solids_volume / (g.area * (h - g.d))),
            solid_fraction: ms.solid_fraction,
            void_ratio: void_ratio(ms.solid_fraction),
            void_ratio_sphere: void_ratio(vs_sphere),
            sigma_xx: st[0][0],
            sigma_yy: st[1][1],
            sigma_z: st[2][2],
            sigma_z_contact: ms.contact_stress[2][2],
            sigma_z_kinetic: ms.kinetic_stress[2][2],
            tau_xz: s * st[0][2],
            sigma_z_wall: ft[2] / g.area,
            sigma_z_bottom: -fb[2] / g.area,
            sigma_z_servo: self.state.servo.measured_stress,
            tau_xz_wall: -s * fb[0] / g.area,
            tau_xz_top: s * ft[0] / g.area,
            shear_rate_region: -s * ms.velocity_gradient,
            coordination_number: ms.coordination_number(),
            sliding_fraction: ms.sliding_fraction(),
            kinetic_energy: ke,
            flow_velocity: s * mom / mass,
            top_velocity: self.state.servo.layer_velocity,
        };
        let shear_time = self.shear_time();
        let acc = &mut self.state.acc;
        acc.obs.add_scaled(&obs, 1.0);
        acc.samples += 1;
        if self.state.phase == Phase::Shearing
            && let Some(layers) = &self.state.layers
        {
            if acc.layers.len() != layers.count {
                acc.layers = vec![LayerSums::default(); layers.count];
            }
            layers.accumulate(&self.sim, &mut acc.layers);
        }
        if acc.samples == m.record_samples {
            let mut mean = Observables::default();
            mean.add_scaled(&acc.obs, 1.0 / acc.samples as f64);
            let rec = Record {
                time: self.sim.time(),
                shear_time,
                phase: self.state.phase,
                bottom_velocity: bottom_v,
                obs: mean,
                layers: std::mem::take(&mut acc.layers),
            };
            self.state.acc = Accumulator::default();
            self.state.records.push(rec);
            if self.state.phase == Phase::Shearing {
                self.check_finished();
            }
        }
        Ok(())
    }
}
