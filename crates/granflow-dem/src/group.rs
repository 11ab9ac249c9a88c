//! Motion groups: free (integrated) spheres and rigid groups whose motion is prescribed.
//!
//! A prescribed group moves rigidly with the translation velocity V and the angular velocity Ω
//! (about its `center`, which moves with V) that the user or a controller sets before each step;
//! Ω = V = 0 is a fixed group. Contacts between two non-free spheres are not computed (their
//! forces move nothing). After every force pass the engine records, for each group, the total
//! contact force on its spheres and the torque about its centre (periodic axes: minimum-image
//! lever arms).

use serde::{Deserialize, Serialize};

use crate::vec3::Vec3;

/// Index of a motion group (32 bits: a body per group, as rigid clumps and boundary plates need,
/// is not capped at 65,535).
pub type GroupId = u32;

/// How a group moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Motion {
    /// Integrated from forces and gravity (velocity Verlet).
    Free,
    /// Rigid motion prescribed by `velocity`, `angular_velocity`; forces are recorded only.
    Prescribed,
}

/// One motion group and its last recorded load.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Group {
    /// Name (for output).
    pub name: String,
    /// Motion kind.
    pub motion: Motion,
    /// Prescribed translation velocity V, m/s.
    pub velocity: Vec3,
    /// Prescribed angular velocity Ω, rad/s.
    pub angular_velocity: Vec3,
    /// Reference point (rotation centre, torque origin), m; moves with V.
    pub center: Vec3,
    /// Total contact force on the group at the last force pass, N.
    pub force: Vec3,
    /// Total contact torque on the group about `center` at the last force pass, N m.
    pub torque: Vec3,
}

/// The load on a group or a wall at the last force pass.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Load {
    /// Force, N.
    pub force: Vec3,
    /// Torque about the reference point, N m.
    pub torque: Vec3,
}
