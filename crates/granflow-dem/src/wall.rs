//! Walls: infinite planes and cylinders about an axis, behind one interface ([`Wall`]).
//!
//! A wall touches the particles on one side (a plane: the side its normal points to; a
//! cylinder: inside or outside). It translates with a velocity the user or a controller sets,
//! and a cylinder may also spin about its own axis (its surface then moves tangentially, which
//! a frictional contact feels; the wall itself stays where it is). The same contact law as
//! between particles acts, with R* = R and m* = m of the particle (the wall's curvature is
//! neglected, as PFC3D does for its walls), and the wall's own friction. The total force and
//! torque that the particles exert on each wall are recorded every step.

use serde::{Deserialize, Serialize};

use crate::contact::WallMaterial;
use crate::error::{DemError, check_range};
use crate::material::MAX_FRICTION;
use crate::vec3::{Vec3, add, axpy, cross, dot, norm2, scale, sub};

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

/// Which side of a cylinder the particles are on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CylinderSide {
    /// The particles are inside (distance to the axis < radius): the outer wall of an annulus.
    Inside,
    /// The particles are outside: the inner wall of an annulus.
    Outside,
}

/// An infinite circular cylinder about an axis (the inner or outer wall of a ring-shear or
/// cylindrical-shear cell, thesis Sec. 3.3).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CylinderWall {
    /// A point on the axis, m.
    pub axis_point: Vec3,
    /// Direction of the axis (normalised on insertion).
    pub axis: Vec3,
    /// Radius, m (> 0).
    pub radius: f64,
    /// The side the particles are on.
    pub side: CylinderSide,
    /// Translation velocity of the whole cylinder, m/s.
    #[serde(default)]
    pub velocity: Vec3,
    /// Spin about the axis, rad/s (right-handed about `axis`): moves the surface tangentially.
    #[serde(default)]
    pub angular_velocity: f64,
    /// Friction coefficient of the wall (0 for the thesis's frictionless cylinders).
    pub friction: f64,
    /// Wall elasticity.
    #[serde(default)]
    pub material: WallMaterial,
}

impl CylinderWall {
    /// A resting, non-spinning cylinder of particle-like material.
    pub fn new(axis_point: Vec3, axis: Vec3, radius: f64, side: CylinderSide, friction: f64) -> Self {
        Self {
            axis_point,
            axis,
            radius,
            side,
            velocity: [0.0; 3],
            angular_velocity: 0.0,
            friction,
            material: WallMaterial::SameAsParticle,
        }
    }
}

/// A wall of any shape: what the engine's contact detection, force pass, loads and checkpoints
/// see.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Wall {
    /// An infinite plane.
    Plane(PlaneWall),
    /// An infinite cylinder.
    Cylinder(CylinderWall),
}

impl From<PlaneWall> for Wall {
    fn from(w: PlaneWall) -> Self {
        Wall::Plane(w)
    }
}

impl From<CylinderWall> for Wall {
    fn from(w: CylinderWall) -> Self {
        Wall::Cylinder(w)
    }
}

/// Where a sphere centre is relative to a wall.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct WallGap {
    /// Signed distance from the wall surface to the centre, on the particles' side positive, m.
    pub distance: f64,
    /// Unit normal of the wall surface at the closest point, pointing towards the centre.
    pub normal: Vec3,
}

/// Unit vector along `v` (None for a zero or non-finite vector).
fn unit(v: Vec3) -> Option<Vec3> {
    let l = norm2(v).sqrt();
    (l.is_finite() && l > 0.0).then(|| scale(v, 1.0 / l))
}

impl Wall {
    /// Checks the wall and normalises its directions; errors name the field.
    pub(crate) fn validated(self) -> Result<Self, DemError> {
        match self {
            Wall::Plane(mut w) => {
                w.normal = unit(w.normal).ok_or_else(|| {
                    DemError::InvalidSetup("wall.normal must be a non-zero finite vector".into())
                })?;
                check_range("wall.friction", w.friction, 0.0, MAX_FRICTION, false, false)?;
                Ok(Wall::Plane(w))
            }
            Wall::Cylinder(mut c) => {
                c.axis = unit(c.axis).ok_or_else(|| {
                    DemError::InvalidSetup("cylinder.axis must be a non-zero finite vector".into())
                })?;
                check_range("cylinder.radius", c.radius, 0.0, f64::INFINITY, true, true)?;
                check_range("cylinder.friction", c.friction, 0.0, MAX_FRICTION, false, false)?;
                check_range(
                    "cylinder.angular_velocity",
                    c.angular_velocity,
                    f64::NEG_INFINITY,
                    f64::INFINITY,
                    true,
                    true,
                )?;
                for k in 0..3 {
                    check_range(
                        "cylinder.axis_point",
                        c.axis_point[k],
                        f64::NEG_INFINITY,
                        f64::INFINITY,
                        true,
                        true,
                    )?;
                    check_range(
                        "cylinder.velocity",
                        c.velocity[k],
                        f64::NEG_INFINITY,
                        f64::INFINITY,
                        true,
                        true,
                    )?;
                }
                Ok(Wall::Cylinder(c))
            }
        }
    }

    /// The point whose travel decides when the candidate lists are rebuilt, and about which the
    /// wall's torque is recorded: the plane's point, a point on the cylinder's axis.
    pub fn reference_point(&self) -> Vec3 {
        match self {
            Wall::Plane(w) => w.point,
            Wall::Cylinder(c) => c.axis_point,
        }
    }

    /// Moves the wall rigidly so that its reference point is `point`.
    pub(crate) fn set_reference_point(&mut self, point: Vec3) {
        match self {
            Wall::Plane(w) => w.point = point,
            Wall::Cylinder(c) => c.axis_point = point,
        }
    }

    /// Translation velocity, m/s.
    pub fn velocity(&self) -> Vec3 {
        match self {
            Wall::Plane(w) => w.velocity,
            Wall::Cylinder(c) => c.velocity,
        }
    }

    /// Sets the translation velocity.
    pub fn set_velocity(&mut self, velocity: Vec3) {
        match self {
            Wall::Plane(w) => w.velocity = velocity,
            Wall::Cylinder(c) => c.velocity = velocity,
        }
    }

    /// Moves the wall by its velocity over `dt`.
    pub(crate) fn advance(&mut self, dt: f64) {
        match self {
            Wall::Plane(w) => w.point = axpy(w.point, dt, w.velocity),
            Wall::Cylinder(c) => c.axis_point = axpy(c.axis_point, dt, c.velocity),
        }
    }

    /// Friction coefficient.
    pub fn friction(&self) -> f64 {
        match self {
            Wall::Plane(w) => w.friction,
            Wall::Cylinder(c) => c.friction,
        }
    }

    /// Wall elasticity.
    pub fn material(&self) -> WallMaterial {
        match self {
            Wall::Plane(w) => w.material,
            Wall::Cylinder(c) => c.material,
        }
    }

    /// The plane, if it is one.
    pub fn as_plane(&self) -> Option<&PlaneWall> {
        match self {
            Wall::Plane(w) => Some(w),
            Wall::Cylinder(_) => None,
        }
    }

    /// The cylinder, if it is one.
    pub fn as_cylinder(&self) -> Option<&CylinderWall> {
        match self {
            Wall::Cylinder(c) => Some(c),
            Wall::Plane(_) => None,
        }
    }

    /// Distance and normal of a sphere centre `x` (for a plane exactly the arithmetic of the
    /// engine before walls had shapes: dot(x − p, n), n). On a cylinder's axis the radial
    /// direction is undefined; any direction perpendicular to the axis is taken.
    #[inline]
    pub(crate) fn gap(&self, x: Vec3) -> WallGap {
        match self {
            Wall::Plane(w) => WallGap { distance: dot(sub(x, w.point), w.normal), normal: w.normal },
            Wall::Cylinder(c) => {
                let d = sub(x, c.axis_point);
                let radial = sub(d, scale(c.axis, dot(d, c.axis)));
                let rho = norm2(radial).sqrt();
                let e = if rho > 0.0 { scale(radial, 1.0 / rho) } else { perpendicular(c.axis) };
                match c.side {
                    CylinderSide::Inside => WallGap { distance: c.radius - rho, normal: scale(e, -1.0) },
                    CylinderSide::Outside => WallGap { distance: rho - c.radius, normal: e },
                }
            }
        }
    }

    /// Velocity of the wall surface at the point `x` on it (translation, plus the spin of a
    /// cylinder: ω a × (x − c)).
    #[inline]
    pub(crate) fn surface_velocity(&self, x: Vec3) -> Vec3 {
        match self {
            Wall::Plane(w) => w.velocity,
            Wall::Cylinder(c) => {
                if c.angular_velocity == 0.0 {
                    c.velocity
                } else {
                    add(c.velocity, cross(scale(c.axis, c.angular_velocity), sub(x, c.axis_point)))
                }
            }
        }
    }
}

/// A unit vector perpendicular to the unit vector `a`.
fn perpendicular(a: Vec3) -> Vec3 {
    let t = if a[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
    let p = sub(t, scale(a, dot(t, a)));
    scale(p, 1.0 / norm2(p).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cylinder_gaps_inside_and_outside() {
        let outer =
            Wall::from(CylinderWall::new([1.0, 1.0, 0.0], [0.0, 0.0, 2.0], 0.5, CylinderSide::Inside, 0.0))
                .validated()
                .unwrap();
        let g = outer.gap([1.3, 1.0, 7.0]);
        assert!((g.distance - 0.2).abs() < 1e-15);
        assert_eq!(g.normal, [-1.0, 0.0, 0.0]);
        let inner =
            Wall::from(CylinderWall::new([1.0, 1.0, 0.0], [0.0, 0.0, 1.0], 0.5, CylinderSide::Outside, 0.0));
        let g = inner.gap([1.0, 1.8, -3.0]);
        assert!((g.distance - 0.3).abs() < 1e-15);
        assert_eq!(g.normal, [0.0, 1.0, 0.0]);
        // On the axis: a finite distance and a unit normal perpendicular to the axis.
        let g = inner.gap([1.0, 1.0, 0.0]);
        assert_eq!(g.distance, -0.5);
        assert!((norm2(g.normal) - 1.0).abs() < 1e-15 && g.normal[2] == 0.0);
    }

    #[test]
    fn spinning_cylinder_surface_moves_tangentially() {
        let mut c = CylinderWall::new([0.0; 3], [0.0, 0.0, 1.0], 0.5, CylinderSide::Inside, 0.3);
        c.angular_velocity = 2.0;
        let v = Wall::from(c).surface_velocity([0.5, 0.0, 0.1]);
        assert!((v[0]).abs() < 1e-15 && (v[1] - 1.0).abs() < 1e-15 && v[2].abs() < 1e-15, "{v:?}");
    }

    #[test]
    fn bad_walls_name_the_field() {
        let e = Wall::from(CylinderWall::new([0.0; 3], [0.0; 3], 0.5, CylinderSide::Inside, 0.0))
            .validated()
            .unwrap_err()
            .to_string();
        assert!(e.contains("cylinder.axis"), "{e}");
        let e = Wall::from(CylinderWall::new([0.0; 3], [0.0, 0.0, 1.0], -1.0, CylinderSide::Inside, 0.0))
            .validated()
            .unwrap_err()
            .to_string();
        assert!(e.contains("cylinder.radius"), "{e}");
        let e = Wall::from(PlaneWall::new([0.0; 3], [0.0, 0.0, 1.0], f64::NAN))
            .validated()
            .unwrap_err()
            .to_string();
        assert!(e.contains("wall.friction"), "{e}");
    }
}
