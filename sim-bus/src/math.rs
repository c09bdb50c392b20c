//! Small f64 vector, matrix and quaternion helpers for truth and kinematics (no_std, libm).
//!
//! Truth is kept in f64 so that integrating the truth angular velocity over a minute stays far
//! inside the 0.01° consistency budget; device models narrow to f32 only where the real part
//! works in fixed point anyway.

use core::ops::{Add, AddAssign, Mul, Neg, Sub};

/// A 3-vector (metres, m/s², rad/s, µT … depending on use).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Vec3 {
    /// x component.
    pub x: f64,
    /// y component.
    pub y: f64,
    /// z component.
    pub z: f64,
}

impl Vec3 {
    /// The zero vector.
    pub const ZERO: Vec3 = Vec3::new(0.0, 0.0, 0.0);
    /// Unit x.
    pub const X: Vec3 = Vec3::new(1.0, 0.0, 0.0);
    /// Unit y.
    pub const Y: Vec3 = Vec3::new(0.0, 1.0, 0.0);
    /// Unit z.
    pub const Z: Vec3 = Vec3::new(0.0, 0.0, 1.0);

    /// A vector from its components.
    pub const fn new(x: f64, y: f64, z: f64) -> Vec3 {
        Vec3 { x, y, z }
    }
    /// From an array.
    pub const fn from_array(a: [f64; 3]) -> Vec3 {
        Vec3::new(a[0], a[1], a[2])
    }
    /// As an array.
    pub const fn to_array(self) -> [f64; 3] {
        [self.x, self.y, self.z]
    }
    /// As an f32 array (for the fusion crate's f32 maths).
    pub fn to_f32(self) -> [f32; 3] {
        [self.x as f32, self.y as f32, self.z as f32]
    }
    /// Dot product.
    pub fn dot(self, o: Vec3) -> f64 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    /// Cross product.
    pub fn cross(self, o: Vec3) -> Vec3 {
        Vec3::new(
            self.y * o.z - self.z * o.y,
            self.z * o.x - self.x * o.z,
            self.x * o.y - self.y * o.x,
        )
    }
    /// Euclidean length.
    pub fn norm(self) -> f64 {
        libm::sqrt(self.dot(self))
    }
    /// Unit vector in the same direction (the zero vector stays zero).
    pub fn normalized(self) -> Vec3 {
        let n = self.norm();
        if n > 0.0 {
            self * (1.0 / n)
        } else {
            self
        }
    }
    /// Component `i` (0, 1, 2; anything else reads z).
    pub fn get(self, i: usize) -> f64 {
        match i {
            0 => self.x,
            1 => self.y,
            _ => self.z,
        }
    }
}

impl Add for Vec3 {
    type Output = Vec3;
    fn add(self, o: Vec3) -> Vec3 {
        Vec3::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}
impl AddAssign for Vec3 {
    fn add_assign(&mut self, o: Vec3) {
        *self = *self + o;
    }
}
impl Sub for Vec3 {
    type Output = Vec3;
    fn sub(self, o: Vec3) -> Vec3 {
        Vec3::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}
impl Neg for Vec3 {
    type Output = Vec3;
    fn neg(self) -> Vec3 {
        Vec3::new(-self.x, -self.y, -self.z)
    }
}
impl Mul<f64> for Vec3 {
    type Output = Vec3;
    fn mul(self, s: f64) -> Vec3 {
        Vec3::new(self.x * s, self.y * s, self.z * s)
    }
}

/// A 3×3 rotation (or general) matrix, row-major: `m[row][col]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mat3 {
    /// Rows.
    pub m: [[f64; 3]; 3],
}

impl Default for Mat3 {
    fn default() -> Self {
        Mat3::IDENTITY
    }
}

impl Mat3 {
    /// The identity.
    pub const IDENTITY: Mat3 = Mat3 {
        m: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
    };

    /// From three column vectors.
    pub fn from_cols(c0: Vec3, c1: Vec3, c2: Vec3) -> Mat3 {
        Mat3 {
            m: [[c0.x, c1.x, c2.x], [c0.y, c1.y, c2.y], [c0.z, c1.z, c2.z]],
        }
    }
    /// Column `i`.
    pub fn col(&self, i: usize) -> Vec3 {
        let i = i.min(2);
        Vec3::new(self.m[0][i], self.m[1][i], self.m[2][i])
    }
    /// The transpose (the inverse, for a rotation).
    pub fn transpose(&self) -> Mat3 {
        let m = &self.m;
        Mat3 {
            m: [
                [m[0][0], m[1][0], m[2][0]],
                [m[0][1], m[1][1], m[2][1]],
                [m[0][2], m[1][2], m[2][2]],
            ],
        }
    }
    /// Matrix × vector.
    pub fn mul_vec(&self, v: Vec3) -> Vec3 {
        let m = &self.m;
        Vec3::new(
            m[0][0] * v.x + m[0][1] * v.y + m[0][2] * v.z,
            m[1][0] * v.x + m[1][1] * v.y + m[1][2] * v.z,
            m[2][0] * v.x + m[2][1] * v.y + m[2][2] * v.z,
        )
    }
    /// Transpose × vector (the inverse rotation) without forming the transpose.
    pub fn tmul_vec(&self, v: Vec3) -> Vec3 {
        let m = &self.m;
        Vec3::new(
            m[0][0] * v.x + m[1][0] * v.y + m[2][0] * v.z,
            m[0][1] * v.x + m[1][1] * v.y + m[2][1] * v.z,
            m[0][2] * v.x + m[1][2] * v.y + m[2][2] * v.z,
        )
    }
    /// Matrix × matrix.
    pub fn mul_mat(&self, o: &Mat3) -> Mat3 {
        let mut r = [[0.0; 3]; 3];
        for (i, row) in r.iter_mut().enumerate() {
            for (j, cell) in row.iter_mut().enumerate() {
                *cell =
                    self.m[i][0] * o.m[0][j] + self.m[i][1] * o.m[1][j] + self.m[i][2] * o.m[2][j];
            }
        }
        Mat3 { m: r }
    }
    /// Right-handed rotation by `angle` (rad) about the unit vector `axis` (Rodrigues).
    pub fn axis_angle(axis: Vec3, angle: f64) -> Mat3 {
        let (s, c) = (libm::sin(angle), libm::cos(angle));
        let t = 1.0 - c;
        let Vec3 { x, y, z } = axis;
        Mat3 {
            m: [
                [t * x * x + c, t * x * y - s * z, t * x * z + s * y],
                [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
                [t * x * z - s * y, t * y * z + s * x, t * z * z + c],
            ],
        }
    }
    /// Elementary rotation about x.
    pub fn rot_x(a: f64) -> Mat3 {
        Mat3::axis_angle(Vec3::X, a)
    }
    /// Elementary rotation about y.
    pub fn rot_y(a: f64) -> Mat3 {
        Mat3::axis_angle(Vec3::Y, a)
    }
    /// Elementary rotation about z.
    pub fn rot_z(a: f64) -> Mat3 {
        Mat3::axis_angle(Vec3::Z, a)
    }

    /// Board → ENU rotation for heading, pitch, roll (rad), `docs/frames.md`:
    /// `R = Rz(π/2 − h) · Ry(−p) · Rx(r)`.
    pub fn from_hpr(h: f64, p: f64, r: f64) -> Mat3 {
        Mat3::rot_z(core::f64::consts::FRAC_PI_2 - h)
            .mul_mat(&Mat3::rot_y(-p))
            .mul_mat(&Mat3::rot_x(r))
    }

    /// Heading [0, 2π), pitch [−π/2, π/2], roll (−π, π] of a board → ENU rotation
    /// (`docs/frames.md`; the inverse of [`Mat3::from_hpr`] away from pitch ±90°).
    pub fn to_hpr(&self) -> Hpr {
        let x = self.col(0);
        let pitch = libm::asin(x.z.clamp(-1.0, 1.0));
        let mut heading = libm::atan2(x.x, x.y);
        if heading < 0.0 {
            heading += core::f64::consts::TAU;
        }
        if heading >= core::f64::consts::TAU {
            heading -= core::f64::consts::TAU;
        }
        // Row 2 holds the z (up) components of the board's y and z axes: cos p·sin r, cos p·cos r.
        let roll = libm::atan2(self.m[2][1], self.m[2][2]);
        Hpr {
            heading,
            pitch,
            roll,
        }
    }

    /// The rotation as a unit quaternion, scalar first (Shepperd's method).
    pub fn to_quat(&self) -> Quat {
        let m = &self.m;
        let tr = m[0][0] + m[1][1] + m[2][2];
        let q = if tr > 0.0 {
            let s = libm::sqrt(tr + 1.0) * 2.0;
            Quat::new(
                0.25 * s,
                (m[2][1] - m[1][2]) / s,
                (m[0][2] - m[2][0]) / s,
                (m[1][0] - m[0][1]) / s,
            )
        } else if m[0][0] > m[1][1] && m[0][0] > m[2][2] {
            let s = libm::sqrt(1.0 + m[0][0] - m[1][1] - m[2][2]) * 2.0;
            Quat::new(
                (m[2][1] - m[1][2]) / s,
                0.25 * s,
                (m[0][1] + m[1][0]) / s,
                (m[0][2] + m[2][0]) / s,
            )
        } else if m[1][1] > m[2][2] {
            let s = libm::sqrt(1.0 + m[1][1] - m[0][0] - m[2][2]) * 2.0;
            Quat::new(
                (m[0][2] - m[2][0]) / s,
                (m[0][1] + m[1][0]) / s,
                0.25 * s,
                (m[1][2] + m[2][1]) / s,
            )
        } else {
            let s = libm::sqrt(1.0 + m[2][2] - m[0][0] - m[1][1]) * 2.0;
            Quat::new(
                (m[1][0] - m[0][1]) / s,
                (m[0][2] + m[2][0]) / s,
                (m[1][2] + m[2][1]) / s,
                0.25 * s,
            )
        };
        q.normalized()
    }
}

/// Heading, pitch, roll in radians (`docs/frames.md`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Hpr {
    /// Clockwise from magnetic north, [0, 2π).
    pub heading: f64,
    /// Board x above the horizon, [−π/2, π/2].
    pub pitch: f64,
    /// Twist about x, (−π, π].
    pub roll: f64,
}

impl Hpr {
    /// From degrees.
    pub fn from_deg(h: f64, p: f64, r: f64) -> Hpr {
        Hpr {
            heading: h.to_radians(),
            pitch: p.to_radians(),
            roll: r.to_radians(),
        }
    }
    /// The limb vector (board x) in ENU: `(sin h·cos p, cos h·cos p, sin p)` (thesis sec. 4.7).
    pub fn limb_vector(&self) -> Vec3 {
        let (sh, ch) = (libm::sin(self.heading), libm::cos(self.heading));
        let (sp, cp) = (libm::sin(self.pitch), libm::cos(self.pitch));
        Vec3::new(sh * cp, ch * cp, sp)
    }
}

/// A quaternion `w + xi + yj + zk`, scalar first; unit quaternions rotate board → ENU.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quat {
    /// Scalar part.
    pub w: f64,
    /// i.
    pub x: f64,
    /// j.
    pub y: f64,
    /// k.
    pub z: f64,
}

impl Quat {
    /// The identity rotation.
    pub const IDENTITY: Quat = Quat::new(1.0, 0.0, 0.0, 0.0);
    /// From components, scalar first.
    pub const fn new(w: f64, x: f64, y: f64, z: f64) -> Quat {
        Quat { w, x, y, z }
    }
    /// Hamilton product `self ⊗ o`.
    pub fn mul_quat(self, o: Quat) -> Quat {
        Quat::new(
            self.w * o.w - self.x * o.x - self.y * o.y - self.z * o.z,
            self.w * o.x + self.x * o.w + self.y * o.z - self.z * o.y,
            self.w * o.y - self.x * o.z + self.y * o.w + self.z * o.x,
            self.w * o.z + self.x * o.y - self.y * o.x + self.z * o.w,
        )
    }
    /// Conjugate (the inverse of a unit quaternion).
    pub fn conj(self) -> Quat {
        Quat::new(self.w, -self.x, -self.y, -self.z)
    }
    /// Scaled to unit length.
    pub fn normalized(self) -> Quat {
        let n = libm::sqrt(self.w * self.w + self.x * self.x + self.y * self.y + self.z * self.z);
        if n > 0.0 {
            Quat::new(self.w / n, self.x / n, self.y / n, self.z / n)
        } else {
            Quat::IDENTITY
        }
    }
    /// Angle (rad, 0..π) of the rotation taking `self` to `o`.
    pub fn angle_to(self, o: Quat) -> f64 {
        let d = self.conj().mul_quat(o);
        let v = libm::sqrt(d.x * d.x + d.y * d.y + d.z * d.z);
        2.0 * libm::atan2(v, libm::fabs(d.w))
    }
}
