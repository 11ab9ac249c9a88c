//! Unit quaternions for the orientation of rigid bodies, as plain `[w, x, y, z]` arrays.
//!
//! Convention: a body's quaternion q turns body-frame vectors into space-frame vectors,
//! v_space = q ⊗ (0, v_body) ⊗ q̄ (Hamilton product; e.g. Goldstein, Poole & Safko 2002,
//! *Classical Mechanics*, Sec. 4.5). Written by hand rather than taken from `nalgebra` for the
//! same reason as [`crate::vec3`]: the engine keeps its state in plain arrays that sit in
//! structure-of-arrays columns and serialise bit-exactly into checkpoints; the operations are a
//! handful of lines each.

use crate::vec3::Vec3;

/// A quaternion (w, x, y, z); orientations are unit quaternions.
pub type Quat = [f64; 4];

/// The identity rotation.
pub const IDENTITY: Quat = [1.0, 0.0, 0.0, 0.0];

/// Hamilton product a ⊗ b.
#[inline]
pub fn mul(a: Quat, b: Quat) -> Quat {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

/// Conjugate q̄ (the inverse of a unit quaternion).
#[inline]
pub fn conj(q: Quat) -> Quat {
    [q[0], -q[1], -q[2], -q[3]]
}

/// q / |q| (the identity for a zero quaternion, which no orientation is).
#[inline]
pub fn normalize(q: Quat) -> Quat {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    if n == 0.0 || !n.is_finite() {
        return IDENTITY;
    }
    [q[0] / n, q[1] / n, q[2] / n, q[3] / n]
}

/// The rotation matrix R(q) of a unit quaternion (rows), v_space = R v_body.
#[inline]
pub fn to_matrix(q: Quat) -> [Vec3; 3] {
    let [w, x, y, z] = q;
    [
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
        [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
    ]
}

/// R v.
#[inline]
pub fn mat_vec(r: &[Vec3; 3], v: Vec3) -> Vec3 {
    [
        r[0][0] * v[0] + r[0][1] * v[1] + r[0][2] * v[2],
        r[1][0] * v[0] + r[1][1] * v[1] + r[1][2] * v[2],
        r[2][0] * v[0] + r[2][1] * v[1] + r[2][2] * v[2],
    ]
}

/// Rᵀ v.
#[inline]
pub fn mat_t_vec(r: &[Vec3; 3], v: Vec3) -> Vec3 {
    [
        r[0][0] * v[0] + r[1][0] * v[1] + r[2][0] * v[2],
        r[0][1] * v[0] + r[1][1] * v[1] + r[2][1] * v[2],
        r[0][2] * v[0] + r[1][2] * v[1] + r[2][2] * v[2],
    ]
}

/// The unit quaternion of a right-handed rotation by `angle` (rad) about the unit vector `axis`.
pub fn from_axis_angle(axis: Vec3, angle: f64) -> Quat {
    let (s, c) = (0.5 * angle).sin_cos();
    [c, s * axis[0], s * axis[1], s * axis[2]]
}

/// The unit quaternion of a proper rotation matrix (rows; det +1), by Shepperd's method
/// (Shepperd 1978, J. Guidance Control 1, 223: the largest of the four squared components
/// first, for accuracy). The sign is chosen with w ≥ 0.
pub fn from_matrix(r: &[Vec3; 3]) -> Quat {
    let tr = r[0][0] + r[1][1] + r[2][2];
    let q = if tr >= r[0][0].max(r[1][1]).max(r[2][2]) {
        let s = 2.0 * (1.0 + tr).sqrt();
        [0.25 * s, (r[2][1] - r[1][2]) / s, (r[0][2] - r[2][0]) / s, (r[1][0] - r[0][1]) / s]
    } else if r[0][0] >= r[1][1] && r[0][0] >= r[2][2] {
        let s = 2.0 * (1.0 + r[0][0] - r[1][1] - r[2][2]).sqrt();
        [(r[2][1] - r[1][2]) / s, 0.25 * s, (r[0][1] + r[1][0]) / s, (r[0][2] + r[2][0]) / s]
    } else if r[1][1] >= r[2][2] {
        let s = 2.0 * (1.0 + r[1][1] - r[0][0] - r[2][2]).sqrt();
        [(r[0][2] - r[2][0]) / s, (r[0][1] + r[1][0]) / s, 0.25 * s, (r[1][2] + r[2][1]) / s]
    } else {
        let s = 2.0 * (1.0 + r[2][2] - r[0][0] - r[1][1]).sqrt();
        [(r[1][0] - r[0][1]) / s, (r[0][2] + r[2][0]) / s, (r[1][2] + r[2][1]) / s, 0.25 * s]
    };
    let q = normalize(q);
    if q[0] < 0.0 { [-q[0], -q[1], -q[2], -q[3]] } else { q }
}

/// A uniformly distributed random orientation from three uniform numbers in [0, 1)
/// (Shoemake 1992, "Uniform random rotations", Graphics Gems III, 124–132).
pub fn uniform_random(u: [f64; 3]) -> Quat {
    let tau = 2.0 * std::f64::consts::PI;
    let (a, b) = ((1.0 - u[0]).sqrt(), u[0].sqrt());
    let (s1, c1) = (tau * u[1]).sin_cos();
    let (s2, c2) = (tau * u[2]).sin_cos();
    [b * c2, a * s1, a * c1, b * s2]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vec3::{cross, dot, norm};

    fn close(a: Vec3, b: Vec3, tol: f64) -> bool {
        (0..3).all(|k| (a[k] - b[k]).abs() <= tol)
    }

    #[test]
    fn a_quarter_turn_about_z_takes_x_to_y() {
        let q = from_axis_angle([0.0, 0.0, 1.0], std::f64::consts::FRAC_PI_2);
        let r = to_matrix(q);
        assert!(close(mat_vec(&r, [1.0, 0.0, 0.0]), [0.0, 1.0, 0.0], 1e-15));
        // The matrix form equals the sandwich product q ⊗ (0, v) ⊗ q̄.
        let v = [0.3, -1.2, 0.7];
        let s = mul(mul(q, [0.0, v[0], v[1], v[2]]), conj(q));
        assert!(close([s[1], s[2], s[3]], mat_vec(&r, v), 1e-15));
        assert!(close(mat_t_vec(&r, mat_vec(&r, v)), v, 1e-15));
    }

    #[test]
    fn matrices_and_quaternions_round_trip() {
        for u in [[0.1, 0.2, 0.3], [0.9, 0.5, 0.05], [0.5, 0.99, 0.7], [0.0, 0.0, 0.0], [0.999, 0.25, 0.75]] {
            let q = uniform_random(u);
            assert!((norm([q[1], q[2], q[3]]).powi(2) + q[0] * q[0] - 1.0).abs() < 1e-14);
            let r = to_matrix(q);
            // A proper rotation: orthonormal rows, det = +1.
            assert!((dot(cross(r[0], r[1]), r[2]) - 1.0).abs() < 1e-14);
            let back = from_matrix(&r);
            let same = if q[0] < 0.0 { [-q[0], -q[1], -q[2], -q[3]] } else { q };
            for k in 0..4 {
                assert!((back[k] - same[k]).abs() < 1e-13, "{back:?} vs {same:?}");
            }
        }
    }
}
