//! Walls: adding them, their motion and the loads they carry.

use crate::contact::{LawTable, WallContactSpec};
use crate::error::DemError;
use crate::group::Load;
use crate::vec3::Vec3;
use crate::wall::Wall;

use super::*;

impl Simulation {
    /// Adds a wall (a [`crate::PlaneWall`], a [`crate::CylinderWall`] or a [`Wall`]); returns its
    /// index. Directions are normalised; errors name the bad field.
    pub fn add_wall(&mut self, wall: impl Into<Wall>) -> Result<usize, DemError> {
        let wall = wall.into().validated()?;
        self.walls.push(wall);
        self.wall_loads.push(Load::default());
        self.rebuild_law()?;
        self.list_valid = false;
        self.forces_valid = false;
        Ok(self.walls.len() - 1)
    }

    /// The walls.
    pub fn walls(&self) -> &[Wall] {
        &self.walls
    }

    /// Sets a wall's translation velocity.
    pub fn set_wall_velocity(&mut self, wall: usize, velocity: Vec3) {
        self.walls[wall].set_velocity(velocity);
    }

    /// Force (and torque about the wall's reference point: a plane's point, a point on a
    /// cylinder's axis) that the spheres exerted on a wall at the last pass.
    pub fn wall_load(&self, wall: usize) -> Load {
        self.wall_loads[wall]
    }

    pub(crate) fn rebuild_law(&mut self) -> Result<(), DemError> {
        let specs: Vec<WallContactSpec> = self
            .walls
            .iter()
            .map(|w| WallContactSpec { material: w.material(), friction: w.friction() })
            .collect();
        self.law = LawTable::build(&self.cfg.contact, &self.cfg.species, &specs)?;
        Ok(())
    }
}
