//! The engine's check of its own health, run every [`HEALTH_CHECK_INTERVAL`] steps by
//! [`Simulation::step`]: a blown-up run stops with an error naming the step, the sphere and the
//! likely cause, instead of writing non-finite or meaningless numbers.
//!
//! Checked: every free sphere's position, velocity and spin is finite, and no contact overlaps
//! by more than [`MAX_OVERLAP_FRACTION`] of the smaller radius. Hertz and Hooke contacts are
//! small-overlap laws (δ ≪ R); at half the radius the contact law, the neighbour list's skin and
//! the time step have all been left behind, which in practice means a time step far above the
//! critical one, absurd initial velocities or an absurd body force.

use crate::error::DemError;

use super::*;

/// Steps between two health checks (a check costs about one pass over the contacts; at this
/// interval it is below 0.1 % of the run time).
pub const HEALTH_CHECK_INTERVAL: u64 = 1000;

/// Largest accepted overlap of a contact as a fraction of the smaller radius (of the sphere's
/// radius for a wall contact).
pub const MAX_OVERLAP_FRACTION: f64 = 0.5;

impl Simulation {
    /// Checks that the state is finite and that no contact overlaps by more than
    /// [`MAX_OVERLAP_FRACTION`] of the smaller radius; the error names the step, the sphere's
    /// id and the likely causes. [`Simulation::step`] calls it every [`HEALTH_CHECK_INTERVAL`]
    /// steps; callers may call it at any time.
    pub fn check_health(&self) -> Result<(), DemError> {
        let p = &self.particles;
        let blown = |what: &str, k: usize, v: Vec3| {
            DemError::Unstable(format!(
                "step {}: sphere id {} has a non-finite {what} {v:?}; the run blew up (time step {} s \
                 against a critical step of {} s, or absurd velocities or body forces)",
                self.step,
                p.id[k],
                self.dt,
                self.critical_time_step()
            ))
        };
        for k in 0..p.len() {
            if !self.free[k] {
                continue;
            }
            if !p.position[k].iter().all(|x| x.is_finite()) {
                return Err(blown("position", k, p.position[k]));
            }
            if !p.velocity[k].iter().all(|x| x.is_finite()) {
                return Err(blown("velocity", k, p.velocity[k]));
            }
            if !p.spin[k].iter().all(|x| x.is_finite()) {
                return Err(blown("spin", k, p.spin[k]));
            }
        }
        let bd = &self.bodies;
        for b in 0..bd.len() {
            let ok = |v: &[f64]| v.iter().all(|x| x.is_finite());
            if !(ok(&bd.position[b])
                && ok(&bd.velocity[b])
                && ok(&bd.angular_momentum[b])
                && ok(&bd.orientation[b]))
            {
                return Err(DemError::Unstable(format!(
                    "step {}: clump id {} has a non-finite state (position {:?}, velocity {:?}, angular \
                     momentum {:?}); the run blew up (time step {} s against a critical step of {} s)",
                    self.step,
                    bd.id[b],
                    bd.position[b],
                    bd.velocity[b],
                    bd.angular_momentum[b],
                    self.dt,
                    self.critical_time_step()
                )));
            }
        }
        let deep = |overlap: f64, radius: f64, who: String| {
            DemError::Unstable(format!(
                "step {}: {who} overlap by {overlap:.3e} m = {:.2} of the smaller radius (more than \
                 {MAX_OVERLAP_FRACTION}); the contacts are not resolved: time step {} s against a \
                 critical step of {} s, or velocities or body forces too large for the stiffness",
                self.step,
                overlap / radius,
                self.dt,
                self.critical_time_step()
            ))
        };
        for c in self.contacts() {
            let r = p.radius[c.index_a].min(p.radius[c.index_b]);
            if c.overlap.is_nan() || c.overlap > MAX_OVERLAP_FRACTION * r {
                return Err(deep(c.overlap, r, format!("spheres id {} and id {}", c.id_a, c.id_b)));
            }
        }
        for c in self.wall_contacts() {
            let r = p.radius[c.index];
            if c.overlap.is_nan() || c.overlap > MAX_OVERLAP_FRACTION * r {
                return Err(deep(c.overlap, r, format!("sphere id {} and wall {}", c.id, c.wall)));
            }
        }
        Ok(())
    }
}
