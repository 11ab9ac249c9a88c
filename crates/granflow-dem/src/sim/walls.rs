//! Walls: adding them, their motion and the loads they carry.

use crate::contact::{LawTable, WallContactSpec};
use crate::error::{DemError, check_range};
use crate::group::Load;
use crate::vec3::{Vec3, norm2, scale};
use crate::wall::PlaneWall;

use super::*;

impl Simulation {
    /// Adds an infinite plane wall; returns its index.
    pub fn add_wall(&mut self, mut wall: PlaneWall) -> Result<usize, DemError> {
        let l = norm2(wall.normal).sqrt();
        if l.is_nan() || l <= 0.0 || !l.is_finite() {
            return Err(DemError::InvalidSetup("wall.normal must be a non-zero finite vector".into()));
        }
        check_range("wall.friction", wall.friction, 0.0, f64::INFINITY, false, true)?;
        wall.normal = scale(wall.normal, 1.0 / l);
        self.walls.push(wall);
        self.wall_loads.push(Load::default());
        self.rebuild_law()?;
        self.list_valid = false;
        self.forces_valid = false;
        Ok(self.walls.len() - 1)
    }

    /// The walls.
    pub fn walls(&self) -> &[PlaneWall] {
        &self.walls
    }

    /// Sets a wall's translation velocity.
    pub fn set_wall_velocity(&mut self, wall: usize, velocity: Vec3) {
        self.walls[wall].velocity = velocity;
    }

    /// Force (and torque about the wall point) that the spheres exerted on a wall at the last pass.
    pub fn wall_load(&self, wall: usize) -> Load {
        self.wall_loads[wall]
    }

    pub(crate) fn rebuild_law(&mut self) -> Result<(), DemError> {
        let specs: Vec<WallContactSpec> = self
            .walls
            .iter()
            .map(|w| WallContactSpec { material: w.material, friction: w.friction })
            .collect();
        self.law = LawTable::build(&self.cfg.contact, &self.cfg.species, &specs)?;
        Ok(())
    }
}
