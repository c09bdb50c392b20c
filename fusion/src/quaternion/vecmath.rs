//! Small fixed-size vector and quaternion maths (`[f32; 4]` as w, x, y, z), kept as plain
//! arrays so the per-sample path has no abstraction cost.

use nalgebra::{Quaternion, UnitQuaternion};

pub(super) type Quat = [f32; 4];
pub(super) type Vec3 = [f32; 3];

pub(super) const IDENTITY: Quat = [1.0, 0.0, 0.0, 0.0];

#[inline]
pub(super) fn qmul(a: Quat, b: Quat) -> Quat {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

#[inline]
pub(super) fn cross(a: Vec3, b: Vec3) -> Vec3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[inline]
pub(super) fn dot(a: Vec3, b: Vec3) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// `q v q⁻¹` for a unit quaternion.
#[inline]
pub(super) fn qrot(q: Quat, v: Vec3) -> Vec3 {
    let u = [q[1], q[2], q[3]];
    let t = cross(u, v);
    let t = [2.0 * t[0], 2.0 * t[1], 2.0 * t[2]];
    let ut = cross(u, t);
    [
        v[0] + q[0] * t[0] + ut[0],
        v[1] + q[0] * t[1] + ut[1],
        v[2] + q[0] * t[2] + ut[2],
    ]
}

#[inline]
pub(super) fn conj(q: Quat) -> Quat {
    [q[0], -q[1], -q[2], -q[3]]
}

/// Normalise; a degenerate quaternion (cannot happen with checked inputs) becomes the identity.
#[inline]
pub(super) fn qnormalise(q: Quat) -> Quat {
    let n2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
    if !(n2 > 1e-20 && n2.is_finite()) {
        return IDENTITY;
    }
    let s = 1.0 / libm::sqrtf(n2);
    [q[0] * s, q[1] * s, q[2] * s, q[3] * s]
}

/// The unit quaternion of rotation vector `r` (rad); exact to fourth order for small angles.
#[inline]
pub(super) fn rotvec_quat(r: Vec3) -> Quat {
    let a2 = dot(r, r);
    if a2 < 0.25 {
        // cos(a/2) and sin(a/2)/a by their series: no trigonometry per sample.
        let c = 1.0 - a2 / 8.0 + a2 * a2 / 384.0;
        let s = 0.5 - a2 / 48.0;
        [c, r[0] * s, r[1] * s, r[2] * s]
    } else {
        let a = libm::sqrtf(a2);
        let s = libm::sinf(0.5 * a) / a;
        [libm::cosf(0.5 * a), r[0] * s, r[1] * s, r[2] * s]
    }
}

/// A rotation about the vertical by `angle`.
#[inline]
pub(super) fn z_rotation(angle: f32) -> Quat {
    rotvec_quat([0.0, 0.0, angle])
}

pub(super) fn to_unit(q: Quat) -> UnitQuaternion<f32> {
    UnitQuaternion::new_unchecked(Quaternion::new(q[0], q[1], q[2], q[3]))
}

pub(super) fn mat3_mul(a: &[[f32; 3]; 3], b: &[[f32; 3]; 3]) -> [[f32; 3]; 3] {
    let mut m = [[0.0; 3]; 3];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    m
}

pub(super) fn mat3_vec(a: &[[f32; 3]; 3], v: Vec3) -> Vec3 {
    [dot(a[0], v), dot(a[1], v), dot(a[2], v)]
}

pub(super) fn inv3(m: &[[f32; 3]; 3]) -> Option<[[f32; 3]; 3]> {
    let c0 = cross(m[1], m[2]);
    let det = dot(m[0], c0);
    if !(det.is_finite() && det.abs() > 1e-36) {
        return None;
    }
    let c1 = cross(m[2], m[0]);
    let c2 = cross(m[0], m[1]);
    let d = 1.0 / det;
    // The inverse's columns are the cofactor rows.
    Some([
        [c0[0] * d, c1[0] * d, c2[0] * d],
        [c0[1] * d, c1[1] * d, c2[1] * d],
        [c0[2] * d, c1[2] * d, c2[2] * d],
    ])
}
