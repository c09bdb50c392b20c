//! Gyro rates → heading/pitch/roll changes: the thesis' eq. 4.6 with the direction multipliers
//! of eq. 4.5, and the exact (textbook) ZYX Euler-angle rates beside it, so the approximation can
//! be measured.
//!
//! Both take `rot = (rot_x, rot_y, rot_z)`, the thesis' aerospace (FRD) body rotations over one
//! sample. From our FLU board rates ω (rad/s) that is `(ω_x·dt, −ω_y·dt, −ω_z·dt)`
//! (`docs/frames.md`, "Gyro rates and thesis eq. 4.6"); see [`thesis_rot`].
//!
//! Where they agree: at pitch 0 and roll 0°, ±90° or 180° the two are identical. Elsewhere eq. 4.6
//! splits a y (or z) rotation between pitch and heading by cos²/sin² of roll, so the two parts
//! sum in *magnitude* to the rotation (eq. 4.2), where the exact rates split it by cos/sin (the
//! parts sum in quadrature); and eq. 4.6 has neither the 1/cos(pitch) of the heading rate nor the
//! tan(pitch) coupling into roll.

use crate::compass::HeadingPitchRoll;

/// Which mapping from body rotations to angle changes a filter uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "std", derive(serde::Serialize, serde::Deserialize))]
pub enum GyroMapping {
    /// Thesis eq. 4.6 (the default: it is the algorithm being reproduced).
    #[default]
    Thesis,
    /// Exact ZYX Euler-angle rates.
    ExactZyx,
}

/// Angle changes (rad) for one sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AngleDelta {
    /// Δheading.
    pub heading: f32,
    /// Δpitch.
    pub pitch: f32,
    /// Δroll.
    pub roll: f32,
}

/// The thesis' `(rot_x, rot_y, rot_z)` from FLU board rates `omega` (rad/s) over `dt` (s).
#[inline]
pub fn thesis_rot(omega: [f32; 3], dt: f32) -> [f32; 3] {
    [omega[0] * dt, -omega[1] * dt, -omega[2] * dt]
}

/// Thesis eq. 4.6 with ρ1 = sign(cos roll), ρ2 = sign(sin roll) (eq. 4.5, where "otherwise"
/// — including exactly 0 — gives −1):
///
/// ```text
/// Δroll    = rot_x
/// Δpitch   = ρ1·rot_y·cos²(roll) − ρ2·rot_z·sin²(roll)
/// Δheading = ρ2·rot_y·sin²(roll) + ρ1·rot_z·cos²(roll)
/// ```
#[inline]
pub fn thesis_delta(roll: f32, rot: [f32; 3]) -> AngleDelta {
    let (s, c) = libm::sincosf(roll);
    let rho1 = if c > 0.0 { 1.0 } else { -1.0 };
    let rho2 = if s > 0.0 { 1.0 } else { -1.0 };
    let (c2, s2) = (c * c, s * s);
    AngleDelta {
        roll: rot[0],
        pitch: rho1 * rot[1] * c2 - rho2 * rot[2] * s2,
        heading: rho2 * rot[1] * s2 + rho1 * rot[2] * c2,
    }
}

/// Smallest |cos(pitch)| the exact rates divide by (cos 89.9°): beyond it heading and roll rates
/// are unbounded (gimbal lock); the garment avoids the region by switching compass frames.
pub const MIN_COS_PITCH: f32 = 1.745e-3;

/// Exact ZYX Euler-angle rates, integrated over one sample (forward Euler):
///
/// ```text
/// Δroll    = rot_x + (rot_y·sin r + rot_z·cos r)·tan p
/// Δpitch   = rot_y·cos r − rot_z·sin r
/// Δheading = (rot_y·sin r + rot_z·cos r) / cos p
/// ```
/// with `|cos p|` clamped to at least [`MIN_COS_PITCH`].
#[inline]
pub fn exact_delta(hpr: HeadingPitchRoll, rot: [f32; 3]) -> AngleDelta {
    let (s, c) = libm::sincosf(hpr.roll);
    let (sp, cp) = libm::sincosf(hpr.pitch);
    let cp = if cp.abs() < MIN_COS_PITCH {
        MIN_COS_PITCH.copysign(if cp == 0.0 { 1.0 } else { cp })
    } else {
        cp
    };
    let yaw_part = rot[1] * s + rot[2] * c;
    AngleDelta {
        roll: rot[0] + yaw_part * sp / cp,
        pitch: rot[1] * c - rot[2] * s,
        heading: yaw_part / cp,
    }
}

/// Apply `mapping` at state `hpr` to rotation `rot`.
#[inline]
pub fn delta(mapping: GyroMapping, hpr: HeadingPitchRoll, rot: [f32; 3]) -> AngleDelta {
    match mapping {
        GyroMapping::Thesis => thesis_delta(hpr.roll, rot),
        GyroMapping::ExactZyx => exact_delta(hpr, rot),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::angles::{hpr_to_quaternion, quaternion_to_hpr, wrap_pi};
    use nalgebra::{UnitQuaternion, Vector3};

    const ROT: f32 = 0.01; // rad: one small step

    fn at(roll_deg: f32) -> HeadingPitchRoll {
        HeadingPitchRoll {
            heading: 0.7,
            pitch: 0.0,
            roll: roll_deg.to_radians(),
        }
    }

    fn near(a: f32, b: f32) -> bool {
        (a - b).abs() < 1e-6
    }

    /// Ground truth for one small step: rotate the board by FLU rates for dt and read angles.
    fn true_delta(h: HeadingPitchRoll, omega: [f32; 3], dt: f32) -> AngleDelta {
        let q = hpr_to_quaternion(h);
        let w = Vector3::from(omega) * dt;
        let q2 = q * UnitQuaternion::from_scaled_axis(w);
        let h2 = quaternion_to_hpr(&q2);
        AngleDelta {
            heading: wrap_pi(h2.heading - h.heading),
            pitch: h2.pitch - h.pitch,
            roll: wrap_pi(h2.roll - h.roll),
        }
    }

    #[test]
    fn roll_0_y_rotation_is_pure_pitch_z_is_pure_heading() {
        // Sec. 4.5.1, fig. 4.4: at roll 0 a y rotation changes only pitch.
        let d = thesis_delta(at(0.0).roll, [0.0, ROT, 0.0]);
        assert!(near(d.pitch, ROT) && near(d.heading, 0.0) && near(d.roll, 0.0));
        let d = thesis_delta(at(0.0).roll, [0.0, 0.0, ROT]);
        assert!(near(d.pitch, 0.0) && near(d.heading, ROT));
        // x rotation is roll at any roll (eq. 4.6a).
        for r in [0.0, 45.0, 90.0, 180.0] {
            let d = thesis_delta(at(r).roll, [ROT, 0.0, 0.0]);
            assert!(near(d.roll, ROT) && near(d.pitch, 0.0) && near(d.heading, 0.0));
        }
    }

    #[test]
    fn roll_90_y_rotation_is_pure_heading() {
        // Sec. 4.5.1, fig. 4.5: at roll 90° a y rotation changes only heading.
        let d = thesis_delta(at(90.0).roll, [0.0, ROT, 0.0]);
        assert!(near(d.pitch, 0.0) && near(d.heading, ROT), "{d:?}");
        // ... and a z rotation only pitch, with the minus sign of eq. 4.6b.
        let d = thesis_delta(at(90.0).roll, [0.0, 0.0, ROT]);
        assert!(near(d.pitch, -ROT) && near(d.heading, 0.0), "{d:?}");
    }

    #[test]
    fn roll_45_splits_equally() {
        // Sec. 4.5.1, fig. 4.6: cos²45° = sin²45° = ½, so a y (or z) rotation splits equally and
        // the magnitudes sum to the rotation (eq. 4.2).
        let d = thesis_delta(at(45.0).roll, [0.0, ROT, 0.0]);
        assert!(
            near(d.pitch, ROT / 2.0) && near(d.heading, ROT / 2.0),
            "{d:?}"
        );
        assert!(near(d.pitch.abs() + d.heading.abs(), ROT));
        let d = thesis_delta(at(45.0).roll, [0.0, 0.0, ROT]);
        assert!(
            near(d.pitch, -ROT / 2.0) && near(d.heading, ROT / 2.0),
            "{d:?}"
        );
        // The exact rates split it by cos/sin instead: ROT/√2 each.
        let e = exact_delta(at(45.0), [0.0, ROT, 0.0]);
        let s = ROT * core::f32::consts::FRAC_1_SQRT_2;
        assert!(near(e.pitch, s) && near(e.heading, s), "{e:?}");
    }

    #[test]
    fn roll_180_negates_pitch() {
        // Sec. 4.5.2: upside down, a positive y rotation gives a negative pitch.
        let d = thesis_delta(at(180.0).roll, [0.0, ROT, 0.0]);
        assert!(near(d.pitch, -ROT) && near(d.heading, 0.0), "{d:?}");
        let d = thesis_delta(at(180.0).roll, [0.0, 0.0, ROT]);
        assert!(near(d.pitch, 0.0) && near(d.heading, -ROT), "{d:?}");
    }

    #[test]
    fn agrees_with_exact_kinematics_at_right_angles_and_level() {
        for r in [0.0, 90.0, 180.0, -90.0] {
            for rot in [
                [0.0, ROT, 0.0],
                [0.0, 0.0, ROT],
                [ROT, 0.0, 0.0],
                [ROT, -ROT, ROT],
            ] {
                let t = thesis_delta(at(r).roll, rot);
                let e = exact_delta(at(r), rot);
                assert!(
                    near(t.heading, e.heading) && near(t.pitch, e.pitch) && near(t.roll, e.roll),
                    "roll {r}: thesis {t:?} exact {e:?}"
                );
            }
        }
    }

    #[test]
    fn exact_rates_match_true_rotation_everywhere() {
        let dt = 1e-3;
        for &(h, p, r) in &[(0.3f32, 0.0f32, 0.0f32), (1.0, 0.5, 0.8), (4.0, -1.0, 2.5)] {
            let s = HeadingPitchRoll {
                heading: h,
                pitch: p,
                roll: r,
            };
            for omega in [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]] {
                let e = exact_delta(s, thesis_rot(omega, dt));
                let t = true_delta(s, omega, dt);
                for (a, b) in [(e.heading, t.heading), (e.pitch, t.pitch), (e.roll, t.roll)] {
                    assert!(
                        (a - b).abs() < 2e-5,
                        "{s:?} {omega:?}: exact {e:?} true {t:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn thesis_signs_match_true_rotation_at_level_roll_0() {
        // The FLU → FRD sign map: positive ω_y (FLU) lowers the nose; positive ω_z turns left
        // (heading decreases).
        let dt = 1e-3;
        let d = thesis_delta(0.0, thesis_rot([0.0, 1.0, 0.0], dt));
        let t = true_delta(at(0.0), [0.0, 1.0, 0.0], dt);
        assert!(d.pitch < 0.0 && (d.pitch - t.pitch).abs() < 2e-5);
        let d = thesis_delta(0.0, thesis_rot([0.0, 0.0, 1.0], dt));
        let t = true_delta(at(0.0), [0.0, 0.0, 1.0], dt);
        assert!(d.heading < 0.0 && (d.heading - t.heading).abs() < 2e-5);
    }

    #[test]
    fn exact_is_finite_at_gimbal_lock() {
        let s = HeadingPitchRoll {
            heading: 0.0,
            pitch: core::f32::consts::FRAC_PI_2,
            roll: 0.3,
        };
        let e = exact_delta(s, [0.01, 0.01, 0.01]);
        assert!(e.heading.is_finite() && e.roll.is_finite());
    }
}
