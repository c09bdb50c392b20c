//! Ground truth: what a board experiences at an instant, derived exactly (no finite differences)
//! from scripted motion.
//!
//! A motion gives, for each of its bodies (a garment segment or a rig's part), a [`BodyState`]:
//! orientation, world angular velocity and acceleration, and the position, velocity and
//! acceleration of the body's origin. Bodies are built as chains of rotations whose angles are
//! smooth scripted signals with analytic first and second derivatives ([`Ang`]), so the angular
//! velocity is the exact derivative of the orientation and the linear acceleration the exact
//! second derivative of the position (the truth consistency tests check both).

use crate::math::{Mat3, Quat, Vec3};

/// Standard gravity, m/s² (the ADXL345 datasheet's g).
pub const STANDARD_GRAVITY: f64 = 9.80665;

/// A scalar signal with its first two time derivatives (value, per second, per second²).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Ang {
    /// Value.
    pub v: f64,
    /// First derivative.
    pub d: f64,
    /// Second derivative.
    pub dd: f64,
}

impl Ang {
    /// A constant.
    pub const fn constant(v: f64) -> Ang {
        Ang { v, d: 0.0, dd: 0.0 }
    }
    /// Sum.
    pub fn plus(self, o: Ang) -> Ang {
        Ang {
            v: self.v + o.v,
            d: self.d + o.d,
            dd: self.dd + o.dd,
        }
    }
    /// Scaled by a constant.
    pub fn scale(self, k: f64) -> Ang {
        Ang {
            v: self.v * k,
            d: self.d * k,
            dd: self.dd * k,
        }
    }
    /// Product (product rule to second order).
    pub fn times(self, o: Ang) -> Ang {
        Ang {
            v: self.v * o.v,
            d: self.d * o.v + self.v * o.d,
            dd: self.dd * o.v + 2.0 * self.d * o.d + self.v * o.dd,
        }
    }
    /// `sin` of the signal (chain rule).
    pub fn sin(self) -> Ang {
        let (s, c) = (libm::sin(self.v), libm::cos(self.v));
        Ang {
            v: s,
            d: c * self.d,
            dd: -s * self.d * self.d + c * self.dd,
        }
    }
    /// `cos` of the signal (chain rule).
    pub fn cos(self) -> Ang {
        let (s, c) = (libm::sin(self.v), libm::cos(self.v));
        Ang {
            v: c,
            d: -s * self.d,
            dd: -c * self.d * self.d - s * self.dd,
        }
    }
    /// Square root (chain rule); the signal must stay positive.
    pub fn sqrt(self) -> Ang {
        let r = libm::sqrt(self.v.max(0.0));
        if r <= 0.0 {
            return Ang::default();
        }
        let d = self.d / (2.0 * r);
        Ang {
            v: r,
            d,
            dd: (self.dd - 2.0 * d * d) / (2.0 * r),
        }
    }
    /// `acos` of the signal (chain rule), clamped to [−1, 1]; the derivatives are those of the
    /// unclamped function, so keep the signal inside (−1, 1).
    pub fn acos(self) -> Ang {
        let x = self.v.clamp(-1.0, 1.0);
        let s2 = (1.0 - x * x).max(1e-12);
        let s = libm::sqrt(s2);
        // d/dt acos x = −ẋ/√(1−x²); d²/dt² = −ẍ/√(1−x²) − x ẋ²/(1−x²)^{3/2}.
        Ang {
            v: libm::acos(x),
            d: -self.d / s,
            dd: -self.dd / s - x * self.d * self.d / (s2 * s),
        }
    }
    /// `atan2(self, x)` (chain rule); not both zero.
    pub fn atan2(self, x: Ang) -> Ang {
        let y = self;
        let r2 = (x.v * x.v + y.v * y.v).max(1e-24);
        // θ̇ = (x ẏ − y ẋ)/r²; θ̈ = (x ÿ − y ẍ)/r² − 2 θ̇ (x ẋ + y ẏ)/r².
        let d = (x.v * y.d - y.v * x.d) / r2;
        Ang {
            v: libm::atan2(y.v, x.v),
            d,
            dd: (x.v * y.dd - y.v * x.dd) / r2 - 2.0 * d * (x.v * x.d + y.v * y.d) / r2,
        }
    }
    /// Quotient (`self / o`, `o` nonzero).
    pub fn over(self, o: Ang) -> Ang {
        let q = self.v / o.v;
        let d = (self.d - q * o.d) / o.v;
        Ang {
            v: q,
            d,
            dd: (self.dd - 2.0 * d * o.d - q * o.dd) / o.v,
        }
    }
    /// In radians, from a signal in degrees.
    pub fn deg(self) -> Ang {
        self.scale(core::f64::consts::PI / 180.0)
    }
    /// `amp · sin(2π·freq·t + phase) + offset`.
    pub fn sine(t: f64, amp: f64, freq_hz: f64, phase: f64, offset: f64) -> Ang {
        let w = core::f64::consts::TAU * freq_hz;
        let (s, c) = (libm::sin(w * t + phase), libm::cos(w * t + phase));
        Ang {
            v: amp * s + offset,
            d: amp * w * c,
            dd: -amp * w * w * s,
        }
    }
    /// Minimum-jerk transition from `a` at `t0` to `b` at `t1` (zero rate and acceleration at
    /// both ends, so chained transitions stay C²): `a + (b − a)(10s³ − 15s⁴ + 6s⁵)`.
    pub fn min_jerk(t: f64, t0: f64, t1: f64, a: f64, b: f64) -> Ang {
        if t <= t0 || t1 <= t0 {
            return Ang::constant(if t1 <= t0 && t >= t1 { b } else { a });
        }
        if t >= t1 {
            return Ang::constant(b);
        }
        let dur = t1 - t0;
        let s = (t - t0) / dur;
        let (s2, s3) = (s * s, s * s * s);
        let k = b - a;
        Ang {
            v: a + k * (10.0 * s3 - 15.0 * s3 * s + 6.0 * s3 * s2),
            d: k * (30.0 * s2 - 60.0 * s3 + 30.0 * s2 * s2) / dur,
            dd: k * (60.0 * s - 180.0 * s2 + 120.0 * s3) / (dur * dur),
        }
    }
    /// The time integral of a [`Ang::min_jerk`] ramp from 0 to `rate` over `[t0, t1]`, zero
    /// before `t0`: a start-up from rest to a constant `rate` (e.g. walking distance).
    pub fn ramp_integral(t: f64, t0: f64, t1: f64, rate: f64) -> Ang {
        if t <= t0 {
            return Ang::default();
        }
        let dur = t1 - t0;
        if t >= t1 || dur <= 0.0 {
            // Integral over the ramp is rate·dur/2 (the min-jerk shape is antisymmetric).
            return Ang {
                v: rate * dur * 0.5 + rate * (t - t1.max(t0)),
                d: rate,
                dd: 0.0,
            };
        }
        let s = (t - t0) / dur;
        let (s2, s3) = (s * s, s * s * s);
        Ang {
            v: rate * dur * (2.5 * s2 * s2 - 3.0 * s3 * s2 + s3 * s3),
            d: rate * (10.0 * s3 - 15.0 * s3 * s + 6.0 * s3 * s2),
            dd: rate * (30.0 * s2 - 60.0 * s3 + 30.0 * s2 * s2) / dur,
        }
    }
    /// Hold-and-move through `(time, value)` keys: constant at each key's value until the next
    /// key's time minus `transition`, then a minimum-jerk move arriving exactly at the key time.
    pub fn keyframes(t: f64, keys: &[(f64, f64)], transition: f64) -> Ang {
        let Some(first) = keys.first() else {
            return Ang::default();
        };
        let mut value = first.1;
        for w in keys.windows(2) {
            let (t1, b) = w[1];
            let t0 = (t1 - transition).max(w[0].0);
            if t < t0 {
                return Ang::constant(value);
            }
            if t < t1 {
                return Ang::min_jerk(t, t0, t1, value, b);
            }
            value = b;
        }
        Ang::constant(value)
    }
}

/// The kinematic state of one rigid body at an instant, in ENU (m, s, rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyState {
    /// Body → ENU rotation.
    pub rotation: Mat3,
    /// Angular velocity, world (ENU) axes, rad/s.
    pub omega: Vec3,
    /// Angular acceleration, world axes, rad/s².
    pub alpha: Vec3,
    /// Position of the body's origin, m.
    pub position: Vec3,
    /// Velocity of the origin, m/s.
    pub velocity: Vec3,
    /// Acceleration of the origin, m/s² (kinematic, gravity not included).
    pub acceleration: Vec3,
}

impl Default for BodyState {
    fn default() -> Self {
        BodyState {
            rotation: Mat3::IDENTITY,
            omega: Vec3::ZERO,
            alpha: Vec3::ZERO,
            position: Vec3::ZERO,
            velocity: Vec3::ZERO,
            acceleration: Vec3::ZERO,
        }
    }
}

impl BodyState {
    /// A body at rest at `position` with orientation `rotation`.
    pub fn at_rest(rotation: Mat3, position: Vec3) -> BodyState {
        BodyState {
            rotation,
            position,
            ..BodyState::default()
        }
    }

    /// With the origin moving along a trajectory given per ENU axis.
    pub fn with_translation(mut self, x: Ang, y: Ang, z: Ang) -> BodyState {
        self.position = Vec3::new(x.v, y.v, z.v);
        self.velocity = Vec3::new(x.d, y.d, z.d);
        self.acceleration = Vec3::new(x.dd, y.dd, z.dd);
        self
    }

    /// Apply a constant rotation on the body side: the new body frame is `rotation · c`.
    pub fn then_const(mut self, c: &Mat3) -> BodyState {
        self.rotation = self.rotation.mul_mat(c);
        self
    }

    /// Apply a scripted rotation about `axis` (a unit vector in the *current body* axes) by the
    /// angle `a` (rad): the new body frame is `rotation · Rot(axis, a)`, with the angular
    /// velocity and acceleration updated exactly
    /// (ω += u·ȧ, α += u·ä + ω_old × u·ȧ, u = rotation·axis).
    pub fn then_axis(mut self, axis: Vec3, a: Ang) -> BodyState {
        let u = self.rotation.mul_vec(axis);
        self.alpha = self.alpha + u * a.dd + self.omega.cross(u) * a.d;
        self.omega += u * a.d;
        self.rotation = self.rotation.mul_mat(&Mat3::axis_angle(axis, a.v));
        self
    }

    /// The state of a point fixed at `offset` (body axes) on this body, with the body frame's
    /// orientation (rigid-body kinematics: a = a₀ + α×r + ω×(ω×r)).
    pub fn at_offset(&self, offset: Vec3) -> BodyState {
        let r = self.rotation.mul_vec(offset);
        BodyState {
            position: self.position + r,
            velocity: self.velocity + self.omega.cross(r),
            acceleration: self.acceleration
                + self.alpha.cross(r)
                + self.omega.cross(self.omega.cross(r)),
            ..*self
        }
    }

    /// Orientation as a scalar-first unit quaternion (board → ENU).
    pub fn quat(&self) -> Quat {
        self.rotation.to_quat()
    }

    /// Angular velocity in body axes (what an ideal gyro measures), rad/s.
    pub fn omega_body(&self) -> Vec3 {
        self.rotation.tmul_vec(self.omega)
    }

    /// Specific force in body axes (what an ideal accelerometer measures), m/s²:
    /// `Rᵀ·(a − g)` with g = (0, 0, −9.80665), so a body lying face up and still reads +g on z.
    pub fn specific_force_body(&self) -> Vec3 {
        self.rotation
            .tmul_vec(self.acceleration + Vec3::new(0.0, 0.0, STANDARD_GRAVITY))
    }
}

/// How a board sits on its body: a rotation (board axes → body axes) and a position (body axes).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Mount {
    /// Board → body rotation.
    pub rotation: Mat3,
    /// Board origin in body axes, m.
    pub offset: Vec3,
}

impl Mount {
    /// A board at `offset` with its axes along the body's.
    pub fn at(offset: Vec3) -> Mount {
        Mount {
            rotation: Mat3::IDENTITY,
            offset,
        }
    }
    /// The board's state given its body's.
    pub fn board_state(&self, body: &BodyState) -> BodyState {
        body.at_offset(self.offset).then_const(&self.rotation)
    }
}

/// A magnetic dipole near the garment (a steel beam, a speaker, a phone), for disturbance tests.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dipole {
    /// Where it is, ENU, m.
    pub position: Vec3,
    /// Its moment, A·m² (ENU). A 1 A·m² moment gives 200 µT on axis at 10 cm, 1.6 µT at 50 cm.
    pub moment: Vec3,
}

impl Dipole {
    /// Its field at `p`, µT: `μ₀/4π · (3(m·r̂)r̂ − m)/r³`.
    pub fn field_at(&self, p: Vec3) -> Vec3 {
        let r = p - self.position;
        let d = r.norm().max(0.01); // closer than 1 cm the dipole model is meaningless anyway
        let rh = r * (1.0 / d);
        let k = 1e-7 / (d * d * d) * 1e6; // T → µT
        (rh * (3.0 * self.moment.dot(rh)) - self.moment) * k
    }
}

/// Maximum number of magnetic disturbances a scene carries (no_std: fixed size).
pub const MAX_DIPOLES: usize = 4;

/// The earth's field plus optional local disturbances.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagneticEnvironment {
    /// Field strength, µT. Default 50 µT (central Europe / Virginia, SENSORS.md and frames.md).
    pub strength_ut: f64,
    /// Inclination below the horizon, degrees. Default 65° (frames.md).
    pub inclination_deg: f64,
    /// Local disturbances.
    pub dipoles: [Option<Dipole>; MAX_DIPOLES],
}

impl Default for MagneticEnvironment {
    fn default() -> Self {
        MagneticEnvironment {
            strength_ut: 50.0,
            inclination_deg: 65.0,
            dipoles: [None; MAX_DIPOLES],
        }
    }
}

impl MagneticEnvironment {
    /// The earth's field alone, ENU µT: `B·(0, cos I, −sin I)` (frames.md).
    pub fn earth(&self) -> Vec3 {
        let i = self.inclination_deg.to_radians();
        Vec3::new(0.0, libm::cos(i), -libm::sin(i)) * self.strength_ut
    }
    /// The total field at `p`, ENU µT.
    pub fn field_at(&self, p: Vec3) -> Vec3 {
        let mut b = self.earth();
        for d in self.dipoles.iter().flatten() {
            b += d.field_at(p);
        }
        b
    }
}

/// The physical inputs of one board's sensors at an instant, in board axes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BoardInputs {
    /// Specific force, m/s².
    pub specific_force: Vec3,
    /// Angular rate, rad/s.
    pub angular_rate: Vec3,
    /// Magnetic field, µT.
    pub field: Vec3,
}

impl BoardInputs {
    /// What a board with state `board` (already including its mount) senses in `env`.
    pub fn from_state(board: &BodyState, env: &MagneticEnvironment) -> BoardInputs {
        BoardInputs {
            specific_force: board.specific_force_body(),
            angular_rate: board.omega_body(),
            field: board.rotation.tmul_vec(env.field_at(board.position)),
        }
    }
}

/// A scripted motion: exact kinematics for each of its bodies at any time.
///
/// Garment motions number their bodies by [`crate::skeleton::Segment`] (0 = torso …
/// 8 = right shin); rigs number theirs from 0 (see each rig's docs).
pub trait Motion {
    /// How many bodies the motion moves.
    fn body_count(&self) -> usize;
    /// The state of body `body` at time `t` (s). Bodies out of range, and times outside the
    /// script, give the nearest defined state (the script holds its first / last pose).
    fn body(&self, body: usize, t: f64) -> BodyState;
    /// Where a board belongs on `body` by default (the garment's sewn-on position, or the rig's
    /// fixture).
    fn default_mount(&self, body: usize) -> Mount;
    /// Length of the script, s.
    fn duration(&self) -> f64;
}

impl<M: Motion + ?Sized> Motion for &M {
    fn body_count(&self) -> usize {
        (**self).body_count()
    }
    fn body(&self, body: usize, t: f64) -> BodyState {
        (**self).body(body, t)
    }
    fn default_mount(&self, body: usize) -> Mount {
        (**self).default_mount(body)
    }
    fn duration(&self) -> f64 {
        (**self).duration()
    }
}
