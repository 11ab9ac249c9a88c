//! Infinite plane walls (sphere–plane contacts, `sphere_plane` in parry's naming).
//!
//! A wall touches the particles on the side its normal points to. It moves with a velocity the
//! user or a controller sets (translation only); the same contact law as between particles acts,
//! with R* = R and m* = m of the particle, and the wall's own friction. The total force that the
//! particles exert on each wall is recorded every step.

use serde::{Deserialize, Serialize};

use crate::contact::WallMaterial;
use crate::vec3::Vec3;

/// An infinite plane wall.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlaneWall {
    /// A point on the plane, m.
    pub point: Vec3,
    /// Unit normal pointing towards the particles (normalised on insertion).
    pub normal: Vec3,
    /// Translation velocity, m/s.
    #[serde(default)]
    pub velocity: Vec3,
    /// Friction coefficient of the wall; a contact uses min(μ_particle, μ_wall).
    pub friction: f64,
    /// Wall elasticity.
    #[serde(default)]
    pub material: WallMaterial,
}

impl PlaneWall {
    /// A resting wall through `point` with normal `normal`, friction `friction`, particle-like material.
    pub fn new(point: Vec3, normal: Vec3, friction: f64) -> Self {
        Self { point, normal, velocity: [0.0; 3], friction, material: WallMaterial::SameAsParticle }
    }
}
