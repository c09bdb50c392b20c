//! The wire's small types: times, vectors, quaternions (Foxglove's shapes, f32 at five
//! decimals) and names.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// A name on the wire: borrowed when written, owned when read.
pub type Name = std::borrow::Cow<'static, str>;

/// Foxglove's time: seconds and nanoseconds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
pub struct Time {
    /// Whole seconds.
    pub sec: u32,
    /// Nanoseconds, < 10⁹.
    pub nsec: u32,
}

impl Time {
    /// From nanoseconds.
    pub fn from_ns(ns: u64) -> Time {
        Time {
            sec: (ns / 1_000_000_000) as u32,
            nsec: (ns % 1_000_000_000) as u32,
        }
    }
}

/// A 3-vector. Values are f32 — the estimates are — so JSON carries their shortest form
/// (about 9 digits) rather than a widened f64's 17.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Vec3 {
    /// x.
    pub x: f32,
    /// y.
    pub y: f32,
    /// z.
    pub z: f32,
}

/// Round to five decimals (10 µm, or 10⁻⁵ of a unit vector ≈ 0.0006°): far below the
/// estimates' accuracy, and the short numbers halve the JSON the recorder formats and
/// compresses.
fn five_decimals(x: f32) -> f32 {
    if x.abs() < 1e6 {
        (x * 1e5).round() / 1e5
    } else {
        x
    }
}

impl From<[f32; 3]> for Vec3 {
    fn from(v: [f32; 3]) -> Vec3 {
        Vec3 {
            x: five_decimals(v[0]),
            y: five_decimals(v[1]),
            z: five_decimals(v[2]),
        }
    }
}

/// A quaternion, Foxglove's field order.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Quat {
    /// x.
    pub x: f32,
    /// y.
    pub y: f32,
    /// z.
    pub z: f32,
    /// w (scalar).
    pub w: f32,
}

impl From<nalgebra::UnitQuaternion<f32>> for Quat {
    fn from(q: nalgebra::UnitQuaternion<f32>) -> Quat {
        Quat {
            x: five_decimals(q.i),
            y: five_decimals(q.j),
            z: five_decimals(q.k),
            w: five_decimals(q.w),
        }
    }
}
